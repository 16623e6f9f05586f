//! Log-log charts: the convergence plot of a case (errors against h or Δt, with slope
//! triangles), the work-precision series, and the benchmarks' labelled log-log plots.

use plotters::coord::combinators::LogCoord;

use super::*;

/// A log-log chart of `series` on `root`, with reference slopes 1 and 2 through the first
/// series' finest point when `slopes`.
pub(super) fn loglog<DB: DrawingBackend>(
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
    draw_lines(&mut chart, series)?;
    if slopes {
        draw_slopes(&mut chart, series, xmax)?;
    }
    legend(&mut chart, legend_position(&all), 14)?;
    root.present()?;
    Ok(())
}

/// A chart with both axes logarithmic.
type LogChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<LogCoord<f64>, LogCoord<f64>>>;

/// Every series as a line with markers: solid with dots, or dashed with triangles.
fn draw_lines<DB: DrawingBackend>(
    chart: &mut LogChart<'_, DB>,
    series: &[Series],
) -> Result<(), Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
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
    Ok(())
}

/// Reference slopes 1 and 2 through the finest point of the first series, up to `xmax`.
fn draw_slopes<DB: DrawingBackend>(
    chart: &mut LogChart<'_, DB>,
    series: &[Series],
    xmax: f64,
) -> Result<(), Box<dyn Error>>
where
    DB::ErrorType: 'static,
{
    for (p, line) in slope_lines(series, xmax) {
        let style = if p == 1.0 {
            BLACK.stroke_width(1)
        } else {
            RGBColor(120, 120, 120).stroke_width(1)
        };
        chart
            .draw_series(DashedLineSeries::new(line, 6, 4, style))?
            .label(format!("slope {p}"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
    }
    Ok(())
}

/// The reference slopes (order, two points) of a convergence chart: orders 1 and 2 from just
/// below the first series' finest point to `xmax` (the chart's right edge; `None`: the one
/// [`loglog`] draws, 1.5 times the largest x).
pub(super) fn slope_lines(
    series: &[Series],
    xmax: impl Into<Option<f64>>,
) -> Vec<(f64, Vec<(f64, f64)>)> {
    let Some(&(x0, y0)) = series.first().and_then(|s| {
        s.points
            .iter()
            .filter(|p| p.1 > 0.0)
            .min_by(|a, b| a.0.total_cmp(&b.0))
    }) else {
        return Vec::new();
    };
    let xmax = xmax.into().unwrap_or_else(|| {
        1.5 * series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|p| p.0 > 0.0 && p.1 > 0.0 && p.0.is_finite() && p.1.is_finite())
            .fold(f64::MIN, |a, p| a.max(p.0))
    });
    [1.0, 2.0]
        .into_iter()
        .map(|p| {
            (
                p,
                vec![
                    (x0, y0 / 1.5),
                    (xmax / 1.2, y0 / 1.5 * (xmax / 1.2 / x0).powf(p)),
                ],
            )
        })
        .collect()
}

/// Where the legend goes: errors falling with x (against run time) leave the upper right free,
/// rising (against h) the lower right.
fn legend_position(all: &[(f64, f64)]) -> SeriesLabelPosition {
    let (n, sx, sy, sxy, sxx) = all.iter().fold((0.0, 0.0, 0.0, 0.0, 0.0), |a, p| {
        let (x, y) = (p.0.ln(), p.1.ln());
        (a.0 + 1.0, a.1 + x, a.2 + y, a.3 + x * y, a.4 + x * x)
    });
    let falling = n * sxy - sx * sy < 0.0 && n * sxx - sx * sx > 0.0;
    if falling {
        SeriesLabelPosition::UpperRight
    } else {
        SeriesLabelPosition::LowerRight
    }
}

/// A case's error against run time: its first measure, the y label, and one (wall time s,
/// error) series per variant (relative to the functional's reference when it has one). What the
/// case's `error_vs_time` plot shows, and the benchmark's work-precision data.
#[allow(clippy::type_complexity)]
pub fn work_series(c: &CaseResult) -> Option<(String, String, Vec<(String, Vec<(f64, f64)>)>)> {
    let measure = c.variants.first()?.analyses.first()?.measure.clone();
    let reference = c.functional_references.get(&measure).map(|r| r.0);
    let curves = c
        .variants
        .iter()
        .map(|v| (v.name.clone(), crate::compare::work(v, &measure, reference)))
        .collect();
    let ylab = if reference.is_some() {
        format!("relative error of {measure}")
    } else {
        format!("relative {measure} error")
    };
    Some((measure, ylab, curves))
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
    })?;
    let mut fig = super::data::FigureData::new(title, x_label, y_label).loglog();
    fig.series = curves
        .iter()
        .map(|(label, points)| {
            super::data::DataSeries::new(
                label.clone(),
                points.clone(),
                super::data::DataStyle::LineMarks,
            )
        })
        .collect();
    super::data::write(dir, stem, &fig)
}
