//! The data behind every figure, for papers: beside each `<stem>.png`/`.svg`, `<stem>.csv`
//! (the plotted points, a header naming the axes with their units and where the numbers came
//! from) and `<stem>.tex` (a pgfplots picture that draws the same figure from that CSV, to
//! `\input` into a paper that loads `pgfplots`).
//!
//! The CSV is long: one row per point, `series,x,y` (and a fourth column for a colour scale),
//! `series` the index of the curve, whose legend text is listed in the header. Header lines
//! start with `#`, which the `.tex` tells pgfplots to skip.

use std::error::Error;
use std::fmt::Write as _;
use std::path::Path;

pub use crate::provenance::{line as provenance_line, utc_now, utc_of};
pub use crate::tex::latex_text;

/// Above this many points pdfLaTeX (TeX Live 2022, default main memory) may run out drawing a
/// figure: measured, 8,660 points fit and 16,385 do not; the `.tex` says so and names lualatex.
const LARGE: usize = 8_000;

/// How a curve is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DataStyle {
    /// A solid line.
    Line,
    /// A solid line with marks at the points.
    LineMarks,
    /// A dashed line (references, predictions, the second of a pair).
    Dashed,
    /// A dashed line with marks.
    DashedMarks,
    /// Marks only.
    Marks,
    /// Marks coloured by the fourth column.
    Scatter,
}

/// One curve of a figure.
#[derive(Clone, Debug)]
pub struct DataSeries {
    /// Legend text.
    pub label: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// The colour value of each point (`Scatter`), else empty.
    pub colour: Vec<f64>,
    /// How it is drawn.
    pub style: DataStyle,
}

impl DataSeries {
    /// A curve without a colour column.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>, style: DataStyle) -> Self {
        Self {
            label: label.into(),
            points,
            colour: Vec::new(),
            style,
        }
    }
}

/// What a figure shows: its axes and curves.
#[derive(Clone, Debug)]
pub struct FigureData {
    /// Caption.
    pub title: String,
    /// x axis label, with its unit.
    pub x_label: String,
    /// y axis label, with its unit.
    pub y_label: String,
    /// Logarithmic x axis.
    pub log_x: bool,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// What the colour column means (a `Scatter` curve), with its unit.
    pub colour_label: Option<String>,
    /// The curves.
    pub series: Vec<DataSeries>,
}

impl FigureData {
    /// A figure with linear axes and no curves yet.
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            log_x: false,
            log_y: false,
            colour_label: None,
            series: Vec::new(),
        }
    }

    /// Both axes logarithmic.
    pub fn loglog(mut self) -> Self {
        self.log_x = true;
        self.log_y = true;
        self
    }
}

/// A CSV field without commas, quotes or line breaks (pgfplots reads no quoting).
fn csv_text(s: &str) -> String {
    s.chars()
        .map(|c| match c {
            ',' => ';',
            '"' => '\'',
            '\n' | '\r' => ' ',
            c => c,
        })
        .collect()
}

/// A number as the CSV holds it: shortest round-trip form, `nan`/`inf` as pgfplots reads them.
fn csv_number(v: f64) -> String {
    if v.is_nan() {
        "nan".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.into()
    } else {
        format!("{v:e}")
    }
}

/// The CSV text of `fig`.
pub fn csv(fig: &FigureData) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# {}", csv_text(&fig.title));
    let _ = writeln!(s, "# written by {}", csv_text(provenance_line()));
    let _ = writeln!(
        s,
        "# x: {}{}",
        csv_text(&fig.x_label),
        if fig.log_x { " (log axis)" } else { "" }
    );
    let _ = writeln!(
        s,
        "# y: {}{}",
        csv_text(&fig.y_label),
        if fig.log_y { " (log axis)" } else { "" }
    );
    if let Some(c) = &fig.colour_label {
        let _ = writeln!(s, "# colour: {}", csv_text(c));
    }
    for (i, ser) in fig.series.iter().enumerate() {
        let _ = writeln!(s, "# series {i}: {}", csv_text(&ser.label));
    }
    let colour = fig.series.iter().any(|ser| !ser.colour.is_empty());
    s.push_str(if colour {
        "series,x,y,colour\n"
    } else {
        "series,x,y\n"
    });
    for (i, ser) in fig.series.iter().enumerate() {
        for (k, &(x, y)) in ser.points.iter().enumerate() {
            let _ = write!(s, "{i},{},{}", csv_number(x), csv_number(y));
            if colour {
                let c = ser.colour.get(k).copied().unwrap_or(f64::NAN);
                let _ = write!(s, ",{}", csv_number(c));
            }
            s.push('\n');
        }
    }
    s
}

/// The pgfplots text that draws `fig` from `<stem>.csv` (in the same folder as the `.tex`, or
/// on TeX's search path).
pub fn tex(fig: &FigureData, stem: &str) -> String {
    let axis = match (fig.log_x, fig.log_y) {
        (true, true) => "loglogaxis",
        (true, false) => "semilogxaxis",
        (false, true) => "semilogyaxis",
        (false, false) => "axis",
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        "% {}\n% Draws {stem}.csv with pgfplots (\\usepackage{{pgfplots}}, \\pgfplotsset{{compat=1.16}} or later).\n% Data {}",
        fig.title.replace('\n', " "),
        provenance_line()
    );
    let points: usize = fig.series.iter().map(|ser| ser.points.len()).sum();
    if points > LARGE {
        let _ = writeln!(
            s,
            "% {points} points: more than pdfLaTeX's default main memory holds; compile with lualatex\n% (dynamic memory) or thin the CSV."
        );
    }
    s.push_str("\\begin{tikzpicture}\n");
    let _ = writeln!(
        s,
        "\\begin{{{axis}}}[\n  title={{{}}},\n  xlabel={{{}}},\n  ylabel={{{}}},\n  width={}\\linewidth, height=0.62\\linewidth,\n  legend pos=outer north east, legend style={{font=\\footnotesize}},\n  unbounded coords=discard,{}\n]",
        latex_text(&fig.title),
        latex_text(&fig.x_label),
        latex_text(&fig.y_label),
        // Room for the colour bar beside the legend.
        if fig.colour_label.is_some() { "0.6" } else { "0.9" },
        match &fig.colour_label {
            Some(c) => format!(
                "\n  colorbar, colormap/viridis, colorbar style={{ylabel={{{}}}}},",
                latex_text(c)
            ),
            None => String::new(),
        }
    );
    for (i, ser) in fig.series.iter().enumerate() {
        let style = match ser.style {
            DataStyle::Line => "no marks",
            DataStyle::LineMarks => "mark=*, mark size=1.5pt",
            DataStyle::Dashed => "no marks, dashed",
            DataStyle::DashedMarks => "dashed, mark=triangle*, mark size=1.8pt",
            DataStyle::Marks => "only marks, mark=*, mark size=0.8pt",
            DataStyle::Scatter => {
                "scatter, only marks, mark=*, mark size=0.6pt, point meta=\\thisrow{colour}"
            }
        };
        let _ = writeln!(
            s,
            "\\addplot+[{style}] table[x=x, y=y, col sep=comma, comment chars={{\\#}}, restrict expr to domain={{\\thisrow{{series}}}}{{{i}:{i}}}] {{{stem}.csv}};\n\\addlegendentry{{{}}}",
            latex_text(&ser.label)
        );
    }
    let _ = writeln!(s, "\\end{{{axis}}}\n\\end{{tikzpicture}}");
    s
}

/// Writes `<stem>.csv` and `<stem>.tex` of `fig` into `dir`, and stamps the chart's
/// `<stem>.svg` and `<stem>.png` there (written just before) with the title and where it came
/// from: an XML comment before the SVG's root, `tEXt` chunks (`Title`, `Comment`) in the PNG.
pub fn write(dir: &Path, stem: &str, fig: &FigureData) -> Result<(), Box<dyn Error>> {
    std::fs::create_dir_all(dir)?;
    crate::files::write_atomic(&dir.join(format!("{stem}.csv")), csv(fig).as_bytes())?;
    crate::files::write_atomic(&dir.join(format!("{stem}.tex")), tex(fig, stem).as_bytes())?;
    let svg = dir.join(format!("{stem}.svg"));
    if let Ok(text) = std::fs::read_to_string(&svg) {
        if !text.starts_with("<!--") {
            // XML comments may not hold "--" (a command line's options): "- -" reads the same.
            let inner = format!(
                "{}; data {stem}.csv; written by {}",
                fig.title,
                provenance_line()
            )
            .replace("--", "- -");
            let note = format!("<!-- {inner} -->\n");
            crate::files::write_atomic(&svg, (note + &text).as_bytes())?;
        }
    }
    let png = dir.join(format!("{stem}.png"));
    if let Ok(bytes) = std::fs::read(&png) {
        if let Some(stamped) = png_with_text(
            &bytes,
            &[("Title", &fig.title), ("Comment", provenance_line())],
        ) {
            crate::files::write_atomic(&png, &stamped)?;
        }
    }
    Ok(())
}

/// The PNG `bytes` with a `tEXt` chunk per `(keyword, text)` after its header chunk (text outside
/// Latin-1 as `?`); `None` if `bytes` is not a PNG that starts with its IHDR chunk.
pub fn png_with_text(bytes: &[u8], texts: &[(&str, &str)]) -> Option<Vec<u8>> {
    const SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];
    // Signature, then IHDR: length 13, type, 13 bytes, CRC.
    if bytes.len() < 33 || bytes[..8] != SIGNATURE || &bytes[12..16] != b"IHDR" {
        return None;
    }
    let mut out = bytes[..33].to_vec();
    for (keyword, text) in texts {
        let mut data = b"tEXt".to_vec();
        data.extend(keyword.bytes());
        data.push(0);
        data.extend(text.chars().map(|c| {
            if (c as u32) < 256 && c != '\0' {
                c as u8
            } else {
                b'?'
            }
        }));
        out.extend(((data.len() - 4) as u32).to_be_bytes());
        out.extend(&data);
        out.extend(crc32(&data).to_be_bytes());
    }
    out.extend(&bytes[33..]);
    Some(out)
}

/// CRC-32 (ISO-HDLC, the PNG chunk checksum).
fn crc32(bytes: &[u8]) -> u32 {
    !bytes.iter().fold(!0u32, |mut c, &b| {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
        c
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn figure() -> FigureData {
        let mut f =
            FigureData::new("mms_2d: stress_l2", "cell size h (m)", "relative σ error").loglog();
        f.series.push(DataSeries::new(
            "paper, first",
            vec![(0.1, 1e-2), (0.05, 5e-3)],
            DataStyle::LineMarks,
        ));
        f.series.push(DataSeries::new(
            "improved_bspline",
            vec![(0.1, f64::NAN)],
            DataStyle::Dashed,
        ));
        f
    }

    #[test]
    fn the_csv_holds_every_point_under_a_header_naming_the_axes_and_series() {
        let text = csv(&figure());
        let rows: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
        assert_eq!(
            rows,
            ["series,x,y", "0,1e-1,1e-2", "0,5e-2,5e-3", "1,1e-1,nan"]
        );
        assert!(text.contains("# x: cell size h (m) (log axis)"));
        assert!(text.contains("# series 0: paper; first"), "{text}");
        assert!(text.contains("# written by mpfv "));
        // Every number parses back to the value plotted.
        assert_eq!("5e-3".parse::<f64>().unwrap(), 5e-3);
    }

    #[test]
    fn the_tex_draws_each_series_from_the_csv_with_latex_safe_text() {
        let t = tex(&figure(), "convergence");
        assert!(t.contains("\\begin{loglogaxis}") && t.contains("\\end{loglogaxis}"));
        assert_eq!(t.matches("{convergence.csv};").count(), 2);
        assert!(t.contains("{\\thisrow{series}}{1:1}"));
        assert!(t.contains("improved\\_bspline"));
        assert!(t.contains("relative $\\sigma$ error"));
        assert!(!t.contains('σ'));
    }

    #[test]
    fn png_text_chunks_follow_the_header_with_their_checksums() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926); // the CRC-32 check value
        assert_eq!(crc32(b"IEND"), 0xAE42_6082); // every PNG's last chunk
        let mut png = vec![0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a, 0, 0, 0, 13];
        png.extend(b"IHDR");
        png.extend([0u8; 17]);
        png.extend([0, 0, 0, 0]);
        png.extend(b"IEND");
        png.extend(0xAE42_6082u32.to_be_bytes());
        let out = png_with_text(&png, &[("Comment", "commit abc, σ")]).unwrap();
        let chunk = &out[33..];
        // "Comment", NUL, "commit abc, ?": 7 + 1 + 13 bytes.
        assert_eq!(&chunk[..4], &21u32.to_be_bytes()[..]);
        assert_eq!(&chunk[4..8], b"tEXt");
        assert_eq!(&chunk[8..29], b"Comment\0commit abc, ?");
        let crc = u32::from_be_bytes(chunk[29..33].try_into().unwrap());
        assert_eq!(crc, crc32(&chunk[4..29]));
        assert_eq!(&out[out.len() - 12..], &png[png.len() - 12..]);
        assert!(png_with_text(b"not a png", &[]).is_none());
    }
}
