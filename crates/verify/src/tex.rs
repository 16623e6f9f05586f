//! Text for LaTeX output (the pgfplots figures of [`crate::plot`] and the booktabs tables of
//! [`crate::report`]).

/// Text for LaTeX: its special characters escaped, and the Greek letters, signs and
/// superscripts the figures use in math mode (so pdfLaTeX needs no Unicode set-up).
pub fn latex_text(s: &str) -> String {
    let mut out = String::new();
    for c in s.chars() {
        let r: &str = match c {
            '\\' => r"\textbackslash{}",
            '_' => r"\_",
            '%' => r"\%",
            '&' => r"\&",
            '#' => r"\#",
            '$' => r"\$",
            '{' => r"\{",
            '}' => r"\}",
            '~' => r"\textasciitilde{}",
            '^' => r"\textasciicircum{}",
            'σ' => r"$\sigma$",
            'ρ' => r"$\rho$",
            'Δ' => r"$\Delta$",
            'φ' => r"$\phi$",
            'ω' => r"$\omega$",
            'λ' => r"$\lambda$",
            'ν' => r"$\nu$",
            'μ' => r"$\mu$",
            'ε' => r"$\varepsilon$",
            'δ' => r"$\delta$",
            'α' => r"$\alpha$",
            'γ' => r"$\gamma$",
            'τ' => r"$\tau$",
            'θ' => r"$\theta$",
            'π' => r"$\pi$",
            '²' => r"$^2$",
            '³' => r"$^3$",
            '⁻' => r"$^-$",
            '¹' => r"$^1$",
            '≥' => r"$\geq$",
            '≤' => r"$\leq$",
            '±' => r"$\pm$",
            '×' => r"$\times$",
            '·' => r"$\cdot$",
            '−' | '–' => "-",
            '—' => "---",
            '≈' => r"$\approx$",
            '√' => r"$\surd$",
            '|' => r"$|$",
            c => {
                out.push(c);
                continue;
            }
        };
        out.push_str(r);
    }
    out
}
