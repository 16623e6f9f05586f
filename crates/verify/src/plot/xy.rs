//! A general x-y line chart (the stress studies' plots).

use super::*;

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

/// Draws `p` on `root`: linear axes (log10 of y when `p.log_y`), every curve in its style.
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
        let pts: Vec<(f64, f64)> = c
            .points
            .iter()
            .copied()
            .filter(keep)
            .map(|q| (q.0, tf(q.1)))
            .collect();
        draw_curve(&mut chart, c, pts, COLOURS[i % COLOURS.len()])?;
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight, 12)?;
    root.present()?;
    Ok(())
}

/// One curve of an [`XyPlot`] in its style and colour, with its legend entry.
fn draw_curve<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    c: &Curve,
    pts: Vec<(f64, f64)>,
    colour: RGBColor,
) -> Result<(), Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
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
    })?;
    super::data::write(dir, stem, &xy_data(plot))
}

/// The data of an [`XyPlot`] (a log y axis is drawn as log10 of y; the CSV keeps y itself).
fn xy_data(plot: &XyPlot) -> super::data::FigureData {
    use super::data::{DataSeries, DataStyle, FigureData};
    let mut fig = FigureData::new(&plot.title, &plot.x_label, &plot.y_label);
    fig.log_y = plot.log_y;
    fig.series = plot
        .curves
        .iter()
        .map(|c| {
            let style = match c.style {
                CurveStyle::LineDots => DataStyle::LineMarks,
                CurveStyle::Line => DataStyle::Line,
                CurveStyle::Dashed => DataStyle::Dashed,
                CurveStyle::Dots => DataStyle::Marks,
            };
            DataSeries::new(c.label.clone(), c.points.clone(), style)
        })
        .collect();
    fig
}
