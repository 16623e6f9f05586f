//! Every chart of a case's report folder, and the paper-vs-recommended charts.

use super::data::{self, DataSeries, DataStyle, FigureData};
use super::*;

/// Writes every chart of a case as SVG and PNG into `dir`, each with its data as CSV and a
/// pgfplots `.tex` ([`data`]): `convergence` and `error_vs_time` (the first analysed measure),
/// `convergence_<measure>` for every other measure, and where the case has them `profile` (1D), `history`, `energy`,
/// `profiles_stress` and `profiles_density` (1D), `shape` (2D) and the paper-vs-recommended charts.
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
    let xlab = match c.study {
        StudyKind::Time => "time step Δt (s), fixed mesh",
        StudyKind::Space | StudyKind::Both => "cell size h (m)",
    };
    convergence_plots(dir, c, &measure, xlab, "convergence", true)?;
    // Every other measure of the case has its own chart (`convergence` is the first's).
    let others = c.other_measures();
    for m in &others {
        convergence_plots(dir, c, m, xlab, &format!("convergence_{m}"), false)?;
    }
    if !c.profiles.is_empty() {
        profile_plot(dir, c)?;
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
            "probe displacement (m)",
            &data,
            c.history_reference
        ));
        // The CSV holds every sample (the chart and the results file a thinned copy).
        let full: Vec<(String, Vec<[f64; 2]>)> = data
            .iter()
            .map(|(k, v)| (k.clone(), c.histories_full.get(k).unwrap_or(v).clone()))
            .collect();
        data::write(
            dir,
            "history",
            &history_data(&htitle, &full, c.history_reference),
        )?;
    }
    if !c.energies.is_empty() {
        let data: Vec<(String, Vec<[f64; 2]>)> = c
            .energies
            .iter()
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        let title = format!("{}: total energy change (exact: 0)", c.name);
        let ylabel = "(E - E(0)) / largest kinetic energy";
        svg_and_png!(dir, "energy", |root| history(
            root, &title, ylabel, &data, None
        ));
        let mut fig = FigureData::new(&title, "time t (s)", ylabel);
        for (name, pts) in &data {
            fig.series.push(DataSeries::new(
                format!("{name} (finest level)"),
                pts.iter().map(|p| (p[0], p[1])).collect(),
                DataStyle::Line,
            ));
        }
        data::write(dir, "energy", &fig)?;
    }
    snapshot_plots(dir, c)?;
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
        let mut fig = FigureData::new(&stitle, "x (m)", "y (m)");
        fig.colour_label = Some("von Mises stress (Pa)".into());
        fig.series.push(DataSeries {
            label: format!("markers ({variant})"),
            points: pts.iter().map(|p| (p[0], p[1])).collect(),
            colour: pts.iter().map(|p| p[2]).collect(),
            style: DataStyle::Scatter,
        });
        fig.series.push(DataSeries::new(
            "2 x FE static tip, Euler-Bernoulli shape",
            c.shape_reference.iter().map(|p| (p[0], p[1])).collect(),
            DataStyle::Dashed,
        ));
        data::write(dir, "shape", &fig)?;
    }
    Ok(())
}

/// `stem` (the measure's relative error against h or Δt, every variant) and, `with_work`,
/// `error_vs_time` (the first measure's error against run time).
fn convergence_plots(
    dir: &Path,
    c: &CaseResult,
    measure: &str,
    xlab: &str,
    stem: &str,
    with_work: bool,
) -> Result<(), Box<dyn Error>> {
    let reference = c.functional_references.get(measure).map(|r| r.0);
    let conv: Vec<Series> = (0..c.variants.len())
        .map(|i| {
            let (h, e) = c.error_series(i, measure);
            Series::solid(c.variants[i].name.clone(), h.into_iter().zip(e).collect())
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
    svg_and_png!(dir, stem, |root| loglog(
        root, &title, xlab, &ylab, &conv, true
    ));
    let mut fig = loglog_data(&title, xlab, &ylab, &conv);
    for (p, line) in super::convergence::slope_lines(&conv, None) {
        fig.series.push(DataSeries::new(
            format!("slope {p}"),
            line,
            DataStyle::Dashed,
        ));
    }
    data::write(dir, stem, &fig)?;
    if !with_work {
        return Ok(());
    }
    // The run-time chart shows the measure `work_series` picks (the first).
    let wtitle = format!("{}: error against run time", c.name);
    svg_and_png!(dir, "error_vs_time", |root| loglog(
        root,
        &wtitle,
        "wall time (s)",
        &ylab,
        &work,
        false
    ));
    data::write(
        dir,
        "error_vs_time",
        &loglog_data(&wtitle, "wall time (s)", &ylab, &work),
    )?;
    Ok(())
}

/// `profile` (1D): the first measured field along the bar at the end time, every variant's
/// finest level against the exact one.
fn profile_plot(dir: &Path, c: &CaseResult) -> Result<(), Box<dyn Error>> {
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
    let mut fig = FigureData::new(&ptitle, "x (m)", unit);
    if let Some((_, first)) = data.first() {
        fig.series.push(DataSeries::new(
            "exact",
            first.iter().map(|p| (p[0], p[2])).collect(),
            DataStyle::Line,
        ));
    }
    for (name, pts) in &data {
        fig.series.push(DataSeries::new(
            name.clone(),
            pts.iter().map(|p| (p[0], p[1])).collect(),
            DataStyle::Marks,
        ));
    }
    data::write(dir, "profile", &fig)?;
    Ok(())
}

/// `profiles_stress` and `profiles_density` (1D): the first variant's finest level along the
/// bar at several times, against the exact profiles.
fn snapshot_plots(dir: &Path, c: &CaseResult) -> Result<(), Box<dyn Error>> {
    let Some((variant, snaps)) = c.snapshots.iter().next() else {
        return Ok(());
    };
    let pick = |a: usize, b: usize| -> Vec<(f64, Vec<[f64; 3]>)> {
        snaps
            .iter()
            .map(|(t, rows)| (*t, rows.iter().map(|r| [r[0], r[a], r[b]]).collect()))
            .collect()
    };
    let (stress, density) = (pick(1, 2), pick(3, 4));
    let in_time = |title: &str, unit: &str, snaps: &[(f64, Vec<[f64; 3]>)]| {
        let mut fig = FigureData::new(title, "x (m)", unit);
        for (t, rows) in snaps {
            fig.series.push(DataSeries::new(
                format!("exact, t = {t:.3e} s"),
                rows.iter().map(|r| (r[0], r[2])).collect(),
                DataStyle::Line,
            ));
            fig.series.push(DataSeries::new(
                format!("numeric, t = {t:.3e} s"),
                rows.iter().map(|r| (r[0], r[1])).collect(),
                DataStyle::Marks,
            ));
        }
        fig
    };
    let st = format!("{}: stress along the bar ({variant}, finest)", c.name);
    svg_and_png!(dir, "profiles_stress", |root| profiles_in_time(
        root,
        &st,
        "stress σ11 (Pa)",
        &stress
    ));
    data::write(
        dir,
        "profiles_stress",
        &in_time(&st, "stress σ11 (Pa)", &stress),
    )?;
    let dt = format!("{}: density along the bar ({variant}, finest)", c.name);
    svg_and_png!(dir, "profiles_density", |root| profiles_in_time(
        root,
        &dt,
        "density ρ (kg/m³)",
        &density
    ));
    data::write(
        dir,
        "profiles_density",
        &in_time(&dt, "density ρ (kg/m³)", &density),
    )?;
    Ok(())
}

/// `paper_vs_recommended` (every measure's error against h or Δt, the paper's solid, the recommended
/// dashed, one colour per measure) and `paper_vs_recommended_time` (the same against run time).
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
        for (j, v) in [p, i].into_iter().enumerate() {
            let (h, e) = c.error_series(v, &m.measure);
            let label = format!("{} {}", c.variants[v].name, m.measure);
            let series = |points| Series {
                label: label.clone(),
                points,
                dashed: j == 1,
                colour: Some(k),
            };
            conv.push(series(h.into_iter().zip(e).collect()));
            work.push(series(crate::compare::work(
                &c.variants[v],
                &m.measure,
                reference,
            )));
        }
    }
    let title = format!(
        "{}: {} (solid) vs {} (dashed)",
        c.name, cmp.variants[0], cmp.variants[1]
    );
    svg_and_png!(dir, "paper_vs_recommended", |root| loglog(
        root,
        &title,
        xlab,
        "relative error",
        &conv,
        false
    ));
    data::write(
        dir,
        "paper_vs_recommended",
        &loglog_data(&title, xlab, "relative error", &conv),
    )?;
    let wtitle = format!("{}: error against run time", c.name);
    svg_and_png!(dir, "paper_vs_recommended_time", |root| loglog(
        root,
        &wtitle,
        "wall time (s)",
        "relative error",
        &work,
        false
    ));
    data::write(
        dir,
        "paper_vs_recommended_time",
        &loglog_data(&wtitle, "wall time (s)", "relative error", &work),
    )?;
    Ok(())
}

/// The data of a log-log chart of [`Series`]: solid lines with marks, or dashed.
fn loglog_data(title: &str, x_label: &str, y_label: &str, series: &[Series]) -> FigureData {
    let mut fig = FigureData::new(title, x_label, y_label).loglog();
    fig.series = series
        .iter()
        .map(|s| {
            let style = if s.dashed {
                DataStyle::DashedMarks
            } else {
                DataStyle::LineMarks
            };
            DataSeries::new(s.label.clone(), s.points.clone(), style)
        })
        .collect();
    fig
}

/// The data of the probe history chart: one line per variant, and the reference static value
/// and twice it as dashed lines.
fn history_data(
    title: &str,
    data: &[(String, Vec<[f64; 2]>)],
    reference: Option<f64>,
) -> FigureData {
    let mut fig = FigureData::new(title, "time t (s)", "probe displacement (m)");
    let t_max = data
        .iter()
        .flat_map(|d| d.1.iter().map(|p| p[0]))
        .fold(0.0f64, f64::max);
    if let Some(r) = reference {
        for (value, label) in [(r, "reference static"), (2.0 * r, "2 x reference static")] {
            fig.series.push(DataSeries::new(
                label,
                vec![(0.0, value), (t_max, value)],
                DataStyle::Dashed,
            ));
        }
    }
    for (name, pts) in data {
        fig.series.push(DataSeries::new(
            format!("{name} (finest level)"),
            pts.iter().map(|p| (p[0], p[1])).collect(),
            DataStyle::Line,
        ));
    }
    fig
}
