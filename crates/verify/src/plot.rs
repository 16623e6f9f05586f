//! Plots (plotters, SVG and PNG). Text is rendered from DejaVu Sans embedded through the `dejavu`
//! crate and registered with plotters' ab_glyph backend: no system font packages are needed.

use std::error::Error;
use std::path::Path;
use std::sync::Once;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::case::StudyKind;
use crate::study::CaseResult;

static FONT: Once = Once::new();

/// Plot size in pixels (SVG user units).
const SIZE: (u32, u32) = (800, 560);

/// Draws one plot twice, as `<stem>.svg` and `<stem>.png` in `dir` (plotters' backends are
/// different types, so a closure cannot serve both).
macro_rules! svg_and_png {
    ($dir:expr, $stem:expr, |$root:ident| $draw:expr) => {{
        crate::files::write_via_temp(&$dir.join(concat!($stem, ".svg")), |path| {
            let $root = SVGBackend::new(path, SIZE).into_drawing_area();
            $draw?;
            Ok::<(), Box<dyn Error>>(())
        })?;
        crate::files::write_via_temp(&$dir.join(concat!($stem, ".png")), |path| {
            let $root = BitMapBackend::new(path, SIZE).into_drawing_area();
            $draw?;
            Ok::<(), Box<dyn Error>>(())
        })?;
    }};
}

/// How the y ticks of a [`linear_chart`] are written.
#[derive(Clone, Copy)]
enum Ticks {
    /// plotters' default.
    Plain,
    /// Scientific notation with this many decimals.
    Sci(usize),
    /// The axis holds log10 of the value: ticks as `1e<v>`.
    Pow10,
}

/// A linear x–y chart with the suite's caption, margins, fonts, axis labels and y ticks.
fn linear_chart<'a, DB>(
    area: &'a DrawingArea<DB, Shift>,
    (title, title_size): (&str, u32),
    y_area: u32,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
    (x_desc, y_desc): (&str, &str),
    ticks: Ticks,
) -> Result<ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>, Box<dyn Error>>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
{
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", title_size).into_font())
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(y_area)
        .build_cartesian_2d(x, y)?;
    let fmt = |v: &f64| match ticks {
        Ticks::Sci(d) => format!("{v:.d$e}"),
        Ticks::Pow10 => format!("1e{v:.1}"),
        Ticks::Plain => format!("{v}"),
    };
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16));
    if !matches!(ticks, Ticks::Plain) {
        mesh.y_label_formatter(&fmt);
    }
    mesh.draw()?;
    Ok(chart)
}

/// The legend box every plot uses: white, framed, at `pos`, labels at `size` px.
fn legend<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    pos: SeriesLabelPosition,
    size: u32,
) -> Result<(), Box<dyn Error>>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    CT: CoordTranslate,
{
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", size))
        .position(pos)
        .draw()?;
    Ok(())
}

/// Registers the embedded font as "sans-serif" (idempotent).
pub fn register_font() {
    FONT.call_once(|| {
        // The bytes are a valid TTF shipped by the dejavu crate; failure would be a packaging bug.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

const COLOURS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
];

/// A line on a log-log plot: solid or dashed, in the next colour of the palette or a given one.
struct Series {
    label: String,
    points: Vec<(f64, f64)>,
    dashed: bool,
    colour: Option<usize>,
}

impl Series {
    fn solid(label: String, points: Vec<(f64, f64)>) -> Self {
        Self {
            label,
            points,
            dashed: false,
            colour: None,
        }
    }
}

fn loglog<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    slopes: bool,
) -> Result<(), Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let all: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(|p| p.0 > 0.0 && p.1 > 0.0 && p.0.is_finite() && p.1.is_finite())
        .collect();
    if all.is_empty() {
        root.draw(&Text::new(
            format!("{title}: no data"),
            (20, 20),
            ("sans-serif", 20).into_font(),
        ))?;
        return Ok(());
    }
    let (xmin, xmax) = all
        .iter()
        .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p.0), a.1.max(p.0)));
    let (ymin, ymax) = all
        .iter()
        .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p.1), a.1.max(p.1)));
    let (xmin, xmax) = (xmin / 1.5, xmax * 1.5);
    let (ymin, ymax) = (ymin / 3.0, ymax * 3.0);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22).into_font())
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d((xmin..xmax).log_scale(), (ymin..ymax).log_scale())?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .x_label_formatter(&|v| format!("{v:.1e}"))
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .draw()?;
    for (i, s) in series.iter().enumerate() {
        let c = COLOURS[s.colour.unwrap_or(i) % COLOURS.len()];
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|p| p.0 > 0.0 && p.1 > 0.0 && p.1.is_finite())
            .collect();
        if s.dashed {
            chart
                .draw_series(DashedLineSeries::new(pts.clone(), 8, 5, c.stroke_width(2)))?
                .label(s.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 8, y)], c.stroke_width(2))
                });
            chart.draw_series(pts.iter().map(|p| TriangleMarker::new(*p, 5, c.filled())))?;
        } else {
            chart
                .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))?
                .label(s.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
            chart.draw_series(pts.iter().map(|p| Circle::new(*p, 4, c.filled())))?;
        }
    }
    if slopes {
        // Reference slopes through the finest point of the first series.
        if let Some(&(x0, y0)) = series.first().and_then(|s| {
            s.points
                .iter()
                .filter(|p| p.1 > 0.0)
                .min_by(|a, b| a.0.total_cmp(&b.0))
        }) {
            for (p, style) in [
                (1.0, BLACK.stroke_width(1)),
                (2.0, RGBColor(120, 120, 120).stroke_width(1)),
            ] {
                let line = vec![
                    (x0, y0 / 1.5),
                    (xmax / 1.2, y0 / 1.5 * (xmax / 1.2 / x0).powf(p)),
                ];
                chart
                    .draw_series(DashedLineSeries::new(line, 6, 4, style))?
                    .label(format!("slope {p}"))
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
            }
        }
    }
    // Errors falling with x (against run time) leave the upper right free, rising (against h)
    // the lower right.
    let (n, sx, sy, sxy, sxx) = all.iter().fold((0.0, 0.0, 0.0, 0.0, 0.0), |a, p| {
        let (x, y) = (p.0.ln(), p.1.ln());
        (a.0 + 1.0, a.1 + x, a.2 + y, a.3 + x * y, a.4 + x * x)
    });
    let falling = n * sxy - sx * sy < 0.0 && n * sxx - sx * sx > 0.0;
    let position = if falling {
        SeriesLabelPosition::UpperRight
    } else {
        SeriesLabelPosition::LowerRight
    };
    legend(&mut chart, position, 14)?;
    root.present()?;
    Ok(())
}

fn profile<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    y_label: &str,
    data: &[(String, Vec<[f64; 3]>)],
) -> Result<(), Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let all: Vec<[f64; 3]> = data.iter().flat_map(|d| d.1.iter().copied()).collect();
    if all.is_empty() {
        return Ok(());
    }
    let (xmin, xmax) = all
        .iter()
        .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p[0]), a.1.max(p[0])));
    let (ymin, ymax) = all.iter().fold((f64::MAX, f64::MIN), |a, p| {
        (a.0.min(p[1]).min(p[2]), a.1.max(p[1]).max(p[2]))
    });
    let pad = 0.08 * (ymax - ymin).max(1e-30);
    let mut chart = linear_chart(
        &root,
        (title, 22),
        80,
        xmin..xmax,
        (ymin - pad)..(ymax + pad),
        ("x (m)", y_label),
        Ticks::Sci(2),
    )?;
    let exact: Vec<(f64, f64)> = data[0].1.iter().map(|p| (p[0], p[2])).collect();
    chart
        .draw_series(LineSeries::new(exact, BLACK.stroke_width(2)))?
        .label("exact")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    for (i, (name, pts)) in data.iter().enumerate() {
        let c = COLOURS[i % COLOURS.len()];
        chart
            .draw_series(pts.iter().map(|p| Circle::new((p[0], p[1]), 2, c.filled())))?
            .label(name.clone())
            .legend(move |(x, y)| Circle::new((x + 10, y), 3, c.filled()));
    }
    legend(&mut chart, SeriesLabelPosition::MiddleRight, 14)?;
    root.present()?;
    Ok(())
}

/// Probe displacement against time, one line per variant, with the reference static value and
/// twice it (the peak of an undamped response to a suddenly applied load) when there is one.
fn history<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    data: &[(String, Vec<[f64; 2]>)],
    reference: Option<f64>,
) -> Result<(), Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let all: Vec<[f64; 2]> = data.iter().flat_map(|d| d.1.iter().copied()).collect();
    if all.is_empty() {
        return Ok(());
    }
    let t_max = all.iter().fold(0.0f64, |a, p| a.max(p[0]));
    let mut lo = all.iter().fold(f64::MAX, |a, p| a.min(p[1]));
    let mut hi = all.iter().fold(f64::MIN, |a, p| a.max(p[1]));
    if let Some(r) = reference {
        lo = lo.min(2.0 * r).min(0.0);
        hi = hi.max(2.0 * r).max(0.0);
    }
    let pad = 0.08 * (hi - lo).max(1e-30);
    let mut chart = linear_chart(
        &root,
        (title, 22),
        80,
        0.0..t_max,
        (lo - pad)..(hi + pad),
        ("time t (s)", "probe displacement (m)"),
        Ticks::Sci(2),
    )?;
    if let Some(r) = reference {
        for (value, label) in [(r, "reference static"), (2.0 * r, "2 x reference static")] {
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(0.0, value), (t_max, value)],
                    6,
                    4,
                    BLACK.stroke_width(1),
                ))?
                .label(label)
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(1))
                });
        }
    }
    for (i, (name, pts)) in data.iter().enumerate() {
        let c = COLOURS[i % COLOURS.len()];
        chart
            .draw_series(LineSeries::new(
                pts.iter().map(|p| (p[0], p[1])),
                c.stroke_width(2),
            ))?
            .label(format!("{name} (finest level)"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight, 14)?;
    root.present()?;
    Ok(())
}

/// Markers at one time coloured by von Mises stress (colour bar in MPa), with a reference
/// deflection curve over them.
fn shape<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    points: &[[f64; 3]],
    reference: &[[f64; 2]],
    reference_label: &str,
) -> Result<(), Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    use plotters::style::colors::colormaps::ViridisRGB;
    root.fill(&WHITE)?;
    let finite: Vec<&[f64; 3]> = points.iter().filter(|p| p[2].is_finite()).collect();
    if finite.is_empty() {
        return Ok(());
    }
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in finite
        .iter()
        .map(|p| [p[0], p[1]])
        .chain(reference.iter().copied())
    {
        x0 = x0.min(p[0]);
        x1 = x1.max(p[0]);
        y0 = y0.min(p[1]);
        y1 = y1.max(p[1]);
    }
    let (px, py) = (0.03 * (x1 - x0).max(1e-30), 0.08 * (y1 - y0).max(1e-30));
    let vmax = finite.iter().fold(0.0f64, |a, p| a.max(p[2])) / 1e6;
    let vmax = if vmax > 0.0 { vmax } else { 1.0 };
    let (left, right) = root.split_horizontally(SIZE.0 - 110);
    let mut chart = linear_chart(
        &left,
        (title, 18),
        80,
        (x0 - px)..(x1 + px),
        (y0 - py)..(y1 + py),
        ("x (m)", "y (m)"),
        Ticks::Plain,
    )?;
    chart.draw_series(finite.iter().map(|p| {
        let c: RGBColor = ViridisRGB.get_color_normalized(p[2] / 1e6, 0.0, vmax);
        Circle::new((p[0], p[1]), 2, c.filled())
    }))?;
    if !reference.is_empty() {
        chart
            .draw_series(DashedLineSeries::new(
                reference.iter().map(|p| (p[0], p[1])),
                8,
                5,
                RED.stroke_width(2),
            ))?
            .label(reference_label)
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
        legend(&mut chart, SeriesLabelPosition::LowerLeft, 14)?;
    }
    let mut bar = ChartBuilder::on(&right)
        .margin_top(40)
        .margin_bottom(57)
        .margin_right(8)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..1.0, 0.0..vmax)?;
    bar.configure_mesh()
        .disable_x_mesh()
        .disable_x_axis()
        .disable_y_mesh()
        .y_desc("von Mises stress (MPa)")
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 14))
        .draw()?;
    let n = 100;
    bar.draw_series((0..n).map(|k| {
        let (a, b) = (vmax * k as f64 / n as f64, vmax * (k + 1) as f64 / n as f64);
        let c: RGBColor = ViridisRGB.get_color_normalized(0.5 * (a + b), 0.0, vmax);
        Rectangle::new([(0.0, a), (1.0, b)], c.filled())
    }))?;
    root.present()?;
    Ok(())
}

/// A 1D field along the bar at several times: exact as lines, numeric as dots, one colour per
/// time.
fn profiles_in_time<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    y_label: &str,
    snaps: &[(f64, Vec<[f64; 3]>)],
) -> Result<(), Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let all: Vec<&[f64; 3]> = snaps.iter().flat_map(|s| s.1.iter()).collect();
    if all.is_empty() {
        return Ok(());
    }
    let (x0, x1) = all
        .iter()
        .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p[0]), a.1.max(p[0])));
    let (y0, y1) = all.iter().fold((f64::MAX, f64::MIN), |a, p| {
        (a.0.min(p[1]).min(p[2]), a.1.max(p[1]).max(p[2]))
    });
    let pad = 0.08 * (y1 - y0).max(1e-30 * y1.abs().max(1.0));
    let mut chart = linear_chart(
        &root,
        (title, 20),
        90,
        x0..x1,
        (y0 - pad)..(y1 + pad),
        ("x (m)", y_label),
        Ticks::Sci(4),
    )?;
    for (i, (t, pts)) in snaps.iter().enumerate() {
        let c = COLOURS[i % COLOURS.len()];
        chart
            .draw_series(LineSeries::new(
                pts.iter().map(|p| (p[0], p[2])),
                c.stroke_width(1),
            ))?
            .label(format!("exact, t = {t:.3e} s"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(1)));
        chart
            .draw_series(pts.iter().map(|p| Circle::new((p[0], p[1]), 2, c.filled())))?
            .label(format!("numeric, t = {t:.3e} s"))
            .legend(move |(x, y)| Circle::new((x + 10, y), 3, c.filled()));
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight, 12)?;
    root.present()?;
    Ok(())
}

/// A case's error against run time: its first measure, the y label, and one (wall time s,
/// error) series per variant (relative to the functional's reference when it has one). What the
/// case's `error_vs_time` plot shows, and the benchmark's work-precision data.
#[allow(clippy::type_complexity)]
pub fn work_series(c: &CaseResult) -> Option<(String, String, Vec<(String, Vec<(f64, f64)>)>)> {
    let measure = c.variants.first()?.analyses.first()?.measure.clone();
    let reference = c.functional_references.get(&measure).map(|r| r.0);
    let rel = |v: f64| match reference {
        Some(r) => ((v - r) / r).abs(),
        None => v,
    };
    let curves = c
        .variants
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let (_, e) = c.measure_series(i, &measure);
            let t: Vec<f64> = v
                .levels
                .iter()
                .filter(|l| {
                    l.error.is_none()
                        && (l.errors.contains_key(&measure) || l.functionals.contains_key(&measure))
                })
                .map(|l| l.run_time)
                .collect();
            (
                v.name.clone(),
                t.into_iter().zip(e).map(|(t, e)| (t, rel(e))).collect(),
            )
        })
        .collect();
    let ylab = if reference.is_some() {
        format!("relative error of {measure}")
    } else {
        format!("relative {measure} error")
    };
    Some((measure, ylab, curves))
}

/// Writes `convergence`, `error_vs_time` and (1D) `profile` plots as SVG and PNG into `dir`.
pub fn case_plots(dir: &Path, c: &CaseResult) -> Result<(), Box<dyn Error>> {
    register_font();
    std::fs::create_dir_all(dir)?;
    let measure = c
        .variants
        .first()
        .and_then(|v| v.analyses.first())
        .map(|a| a.measure.clone());
    let Some(measure) = measure else {
        return Ok(());
    };
    let reference = c.functional_references.get(&measure).map(|r| r.0);
    let rel = |v: f64| match reference {
        Some(r) => ((v - r) / r).abs(),
        None => v,
    };
    let conv: Vec<Series> = (0..c.variants.len())
        .map(|i| {
            let (h, e) = c.measure_series(i, &measure);
            Series::solid(
                c.variants[i].name.clone(),
                h.into_iter().zip(e).map(|(h, e)| (h, rel(e))).collect(),
            )
        })
        .collect();
    let work: Vec<Series> = work_series(c)
        .map(|(_, _, curves)| curves)
        .unwrap_or_default()
        .into_iter()
        .map(|(label, points)| Series::solid(label, points))
        .collect();
    let ylab = if reference.is_some() {
        format!("relative error of {measure}")
    } else {
        format!("relative {measure} error")
    };
    let title = format!("{}: {measure}", c.name);
    let xlab = match c.study {
        StudyKind::Time => "time step Δt (s), fixed mesh",
        StudyKind::Space | StudyKind::Both => "cell size h (m)",
    };
    svg_and_png!(dir, "convergence", |root| loglog(
        root, &title, xlab, &ylab, &conv, true
    ));
    let wtitle = format!("{}: error against run time", c.name);
    svg_and_png!(dir, "error_vs_time", |root| loglog(
        root,
        &wtitle,
        "wall time (s)",
        &ylab,
        &work,
        false
    ));
    if !c.profiles.is_empty() {
        let data: Vec<(String, Vec<[f64; 3]>)> = c
            .profiles
            .iter()
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        let first_field = c
            .variants
            .first()
            .and_then(|v| v.analyses.first())
            .map(|a| a.measure.split('_').next().unwrap_or("").to_string())
            .unwrap_or_default();
        let unit = match first_field.as_str() {
            "velocity" => "velocity v (m/s)",
            "stress" => "stress σ11 (Pa)",
            _ => "density ρ (kg/m³)",
        };
        let ptitle = format!("{}: finest level at the end time", c.name);
        svg_and_png!(dir, "profile", |root| profile(root, &ptitle, unit, &data));
    }
    if !c.histories.is_empty() {
        let data: Vec<(String, Vec<[f64; 2]>)> = c
            .histories
            .iter()
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        let htitle = format!("{}: probe displacement history", c.name);
        svg_and_png!(dir, "history", |root| history(
            root,
            &htitle,
            &data,
            c.history_reference
        ));
    }
    if let Some((variant, snaps)) = c.snapshots.iter().next() {
        let pick = |a: usize, b: usize| -> Vec<(f64, Vec<[f64; 3]>)> {
            snaps
                .iter()
                .map(|(t, rows)| (*t, rows.iter().map(|r| [r[0], r[a], r[b]]).collect()))
                .collect()
        };
        let (stress, density) = (pick(1, 2), pick(3, 4));
        let st = format!("{}: stress along the bar ({variant}, finest)", c.name);
        svg_and_png!(dir, "profiles_stress", |root| profiles_in_time(
            root,
            &st,
            "stress σ11 (Pa)",
            &stress
        ));
        let dt = format!("{}: density along the bar ({variant}, finest)", c.name);
        svg_and_png!(dir, "profiles_density", |root| profiles_in_time(
            root,
            &dt,
            "density ρ (kg/m³)",
            &density
        ));
    }
    if let Some(cmp) = &c.comparison {
        comparison_plots(dir, c, cmp, xlab)?;
    }
    if let Some((variant, (t, pts))) = c.shapes.iter().next() {
        let stitle = format!("{}: markers at t = {t:.3} s ({variant}, finest)", c.name);
        svg_and_png!(dir, "shape", |root| shape(
            root,
            &stitle,
            pts,
            &c.shape_reference,
            "2 x FE static tip, Euler-Bernoulli shape"
        ));
    }
    Ok(())
}

/// `paper_vs_improved` (every measure's error against h or Δt, the paper's solid, the improved
/// dashed, one colour per measure) and `paper_vs_improved_time` (the same against run time).
fn comparison_plots(
    dir: &Path,
    c: &CaseResult,
    cmp: &crate::compare::ComparisonResult,
    xlab: &str,
) -> Result<(), Box<dyn Error>> {
    let index = |name: &str| c.variants.iter().position(|v| v.name == name);
    let (Some(p), Some(i)) = (index(&cmp.variants[0]), index(&cmp.variants[1])) else {
        return Ok(());
    };
    let mut conv = Vec::new();
    let mut work = Vec::new();
    for (k, m) in cmp.measures.iter().enumerate() {
        let reference = c.functional_references.get(&m.measure).map(|r| r.0);
        let rel = |v: f64| match reference {
            Some(r) => ((v - r) / r).abs(),
            None => v,
        };
        for (j, v) in [p, i].into_iter().enumerate() {
            let (h, e) = c.measure_series(v, &m.measure);
            let label = format!("{} {}", c.variants[v].name, m.measure);
            let series = |points| Series {
                label: label.clone(),
                points,
                dashed: j == 1,
                colour: Some(k),
            };
            conv.push(series(h.into_iter().zip(e.into_iter().map(rel)).collect()));
            work.push(series(crate::compare::work(
                &c.variants[v],
                c.study,
                &m.measure,
                &rel,
            )));
        }
    }
    let title = format!(
        "{}: {} (solid) vs {} (dashed)",
        c.name, cmp.variants[0], cmp.variants[1]
    );
    svg_and_png!(dir, "paper_vs_improved", |root| loglog(
        root,
        &title,
        xlab,
        "relative error",
        &conv,
        false
    ));
    let wtitle = format!("{}: error against run time", c.name);
    svg_and_png!(dir, "paper_vs_improved_time", |root| loglog(
        root,
        &wtitle,
        "wall time (s)",
        "relative error",
        &work,
        false
    ));
    Ok(())
}

/// One curve of an [`XyPlot`]: a line, dots, or a dashed line.
#[derive(Clone, Debug)]
pub struct Curve {
    /// Legend text.
    pub label: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// How it is drawn.
    pub style: CurveStyle,
}

/// How a [`Curve`] is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CurveStyle {
    /// A solid line with dots at the points.
    LineDots,
    /// A solid line.
    Line,
    /// A dashed black-ish line (references, predictions).
    Dashed,
    /// Dots only.
    Dots,
}

/// A plot of curves against a linear x axis; y linear or logarithmic (base 10, ticks as powers).
#[derive(Clone, Debug)]
pub struct XyPlot {
    /// Caption.
    pub title: String,
    /// x axis label.
    pub x_label: String,
    /// y axis label.
    pub y_label: String,
    /// Logarithmic y axis (non-positive values are left out).
    pub log_y: bool,
    /// The curves.
    pub curves: Vec<Curve>,
}

fn xy_draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    p: &XyPlot,
) -> Result<(), Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let keep = |q: &(f64, f64)| q.0.is_finite() && q.1.is_finite() && (!p.log_y || q.1 > 0.0);
    let tf = |y: f64| if p.log_y { y.log10() } else { y };
    let all: Vec<(f64, f64)> = p
        .curves
        .iter()
        .flat_map(|c| c.points.iter().copied())
        .filter(keep)
        .map(|q| (q.0, tf(q.1)))
        .collect();
    if all.is_empty() {
        root.draw(&Text::new(
            format!("{}: no data", p.title),
            (20, 20),
            ("sans-serif", 20).into_font(),
        ))?;
        return Ok(());
    }
    let (x0, x1) = all
        .iter()
        .fold((f64::MAX, f64::MIN), |a, q| (a.0.min(q.0), a.1.max(q.0)));
    let (y0, y1) = all
        .iter()
        .fold((f64::MAX, f64::MIN), |a, q| (a.0.min(q.1), a.1.max(q.1)));
    let pad = 0.06 * (y1 - y0).max(if p.log_y { 0.5 } else { 1e-30 });
    let xpad = if x1 > x0 { 0.0 } else { 1.0 };
    let y_label = if p.log_y {
        format!("{} (log scale)", p.y_label)
    } else {
        p.y_label.clone()
    };
    let mut chart = linear_chart(
        &root,
        (&p.title, 20),
        80,
        (x0 - xpad)..(x1 + xpad),
        (y0 - pad)..(y1 + pad),
        (&p.x_label, &y_label),
        if p.log_y { Ticks::Pow10 } else { Ticks::Sci(2) },
    )?;
    for (i, c) in p.curves.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let pts: Vec<(f64, f64)> = c
            .points
            .iter()
            .copied()
            .filter(keep)
            .map(|q| (q.0, tf(q.1)))
            .collect();
        let style = colour.stroke_width(2);
        match c.style {
            CurveStyle::Line | CurveStyle::LineDots => {
                chart
                    .draw_series(LineSeries::new(pts.clone(), style))?
                    .label(c.label.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
                if c.style == CurveStyle::LineDots {
                    chart.draw_series(pts.iter().map(|q| Circle::new(*q, 3, colour.filled())))?;
                }
            }
            CurveStyle::Dashed => {
                chart
                    .draw_series(DashedLineSeries::new(pts, 6, 4, style))?
                    .label(c.label.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
            }
            CurveStyle::Dots => {
                chart
                    .draw_series(pts.iter().map(|q| Circle::new(*q, 3, colour.filled())))?
                    .label(c.label.clone())
                    .legend(move |(x, y)| Circle::new((x + 10, y), 3, colour.filled()));
            }
        }
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight, 12)?;
    root.present()?;
    Ok(())
}

/// Writes `plot` as `<stem>.svg` and `<stem>.png` in `dir`.
pub fn xy_plot(dir: &Path, stem: &str, plot: &XyPlot) -> Result<(), Box<dyn Error>> {
    register_font();
    std::fs::create_dir_all(dir)?;
    crate::files::write_via_temp(&dir.join(format!("{stem}.svg")), |p| {
        xy_draw(SVGBackend::new(p, SIZE).into_drawing_area(), plot)
    })?;
    crate::files::write_via_temp(&dir.join(format!("{stem}.png")), |p| {
        xy_draw(BitMapBackend::new(p, SIZE).into_drawing_area(), plot)
    })
}

/// Writes a log-log plot of labelled point series (lines with dots, no slope triangles) as
/// `<stem>.svg` and `<stem>.png` in `dir`: the benchmark's work-precision and scaling plots.
pub fn loglog_plot(
    dir: &Path,
    stem: &str,
    title: &str,
    x_label: &str,
    y_label: &str,
    curves: &[(String, Vec<(f64, f64)>)],
) -> Result<(), Box<dyn Error>> {
    register_font();
    std::fs::create_dir_all(dir)?;
    let series: Vec<Series> = curves
        .iter()
        .map(|(label, points)| Series::solid(label.clone(), points.clone()))
        .collect();
    crate::files::write_via_temp(&dir.join(format!("{stem}.svg")), |p| {
        loglog(
            SVGBackend::new(p, SIZE).into_drawing_area(),
            title,
            x_label,
            y_label,
            &series,
            false,
        )
    })?;
    crate::files::write_via_temp(&dir.join(format!("{stem}.png")), |p| {
        loglog(
            BitMapBackend::new(p, SIZE).into_drawing_area(),
            title,
            x_label,
            y_label,
            &series,
            false,
        )
    })
}
