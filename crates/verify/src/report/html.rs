//! `index.html`: the gated table and every case's plots.

use super::*;

/// `index.html`: the same table, with links to each case's plots.
pub fn index_html(s: &Summary) -> String {
    let esc = |t: &str| {
        t.replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
    };
    let mut out = String::from("<!doctype html><html><head><meta charset=\"utf-8\"><title>mpfv verification</title><style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}td,th{border:1px solid #999;padding:4px 8px}td.FAIL{background:#f99}td.pass{background:#9f9}td.inconclusive{background:#ff9}td.known{background:#fd9}td.NOT,td.UNEXPECTED{background:#f99}img{max-width:45%}</style></head><body><h1>mpfv verification report</h1>");
    out.push_str(&format!(
        "<p>Commit <code>{}</code>{}, {} cores, {} case(s) side by side on {} solver thread(s) each, {} suite; command <code>{}</code>; started {}.</p>",
        esc(&s.provenance.commit.clone().unwrap_or_default()),
        if s.provenance.dirty == Some(true) { " (with uncommitted changes)" } else { "" },
        s.provenance.cores,
        s.provenance.jobs,
        s.provenance.threads,
        s.provenance.suite.name(),
        esc(&s.provenance.command),
        crate::provenance::utc_of(s.provenance.started)
    ));
    out.push_str("<table><tr><th>case</th><th>variant</th><th>measure</th><th>observed order</th><th>expected</th><th>checked</th><th>verdict</th><th>run time</th></tr>");
    for r in table_rows(s) {
        out.push_str(&format!(
            "<tr><td><a href=\"#{0}\">{0}</a></td><td>{1}</td><td>{2}</td><td>{3}</td><td>{4}</td><td>{5}</td><td class=\"{6}\">{6}</td><td>{7}</td></tr>",
            esc(&r[0]), esc(&r[1]), esc(&r[2]), esc(&r[3]), esc(&r[4]), esc(&r[5]), esc(&r[6]), esc(&r[7])
        ));
    }
    out.push_str("</table>");
    if let Some(checks) = &s.scene_checks {
        out.push_str(&format!(
            "<h2>Scene files</h2><p>Example scenes: {} of {} pass. Refused inputs: {} of {} pass (tables in index.md).</p>",
            checks.examples.iter().filter(|r| r.passed).count(),
            checks.examples.len(),
            checks.refused.iter().filter(|r| r.passed).count(),
            checks.refused.len()
        ));
        for f in checks.failures() {
            out.push_str(&format!("<p class=\"FAIL\">FAIL: {}</p>", esc(&f)));
        }
    }
    for c in &s.cases {
        out.push_str(&format!("<h2 id=\"{0}\">{0}</h2><p>{1}</p><img src=\"{0}/convergence.svg\"><img src=\"{0}/error_vs_time.svg\">", esc(&c.name), esc(&c.description)));
        for m in c.other_measures() {
            out.push_str(&format!(
                "<img src=\"{0}/convergence_{1}.svg\" alt=\"{1}\">",
                esc(&c.name),
                esc(&m)
            ));
        }
        out.push_str(&format!("<p>{}</p>", esc(FIGURE_DATA)));
        if !c.profiles.is_empty() {
            out.push_str(&format!("<img src=\"{}/profile.svg\">", esc(&c.name)));
        }
        if !c.histories.is_empty() {
            out.push_str(&format!("<img src=\"{}/history.svg\">", esc(&c.name)));
        }
        if !c.energies.is_empty() {
            out.push_str(&format!("<img src=\"{}/energy.svg\">", esc(&c.name)));
        }
        if !c.shapes.is_empty() {
            out.push_str(&format!("<img src=\"{}/shape.svg\">", esc(&c.name)));
        }
        if !c.snapshots.is_empty() {
            out.push_str(&format!(
                "<img src=\"{0}/profiles_stress.svg\"><img src=\"{0}/profiles_density.svg\">",
                esc(&c.name)
            ));
        }
        out.push_str("<ul>");
        for v in &c.variants {
            for a in &v.analyses {
                out.push_str(&format!(
                    "<li><b>{}</b>, {}: {}</li>",
                    esc(&v.name),
                    esc(&a.measure),
                    esc(&a.description)
                ));
            }
        }
        out.push_str("</ul>");
    }
    out.push_str("</body></html>");
    out
}
