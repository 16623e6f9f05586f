//! Charts of fields: a 1D profile against the exact one, a probe's history, a 2D body's
//! markers coloured by von Mises stress, and 1D stress and density profiles at several times.

use super::*;

pub(super) fn profile<DB: DrawingBackend>(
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

/// A quantity against time (`ylabel`: the probe displacement, the energy change), one line per
/// variant, with the reference static value and twice it (the peak of an undamped response to a
/// suddenly applied load) when there is one.
pub(super) fn history<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    ylabel: &str,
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
        ("time t (s)", ylabel),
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
pub(super) fn shape<DB: DrawingBackend>(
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
pub(super) fn profiles_in_time<DB: DrawingBackend>(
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
