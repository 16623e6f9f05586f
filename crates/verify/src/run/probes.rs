//! The scene's probes during a run: one history per probe, written as CSV beside the results.

use std::path::Path;

use mpfv_solver::AnySimulation;

use crate::error::At;
use crate::files::write_atomic;
use crate::Error;

/// The scene's probe histories, one row per output time (t = 0 first), written as one CSV per
/// probe beside the results.
pub struct ProbeRecorder {
    targets: mpfv_solver::ProbeTargets,
    columns: Vec<(String, Vec<(String, &'static str)>)>,
    where_: Vec<String>,
    rows: Vec<Vec<Vec<f64>>>,
}

impl ProbeRecorder {
    /// The recorder of `sim`'s probes with the first row (`None` without probes).
    pub fn new(sim: &AnySimulation) -> Option<Self> {
        let columns = sim.probe_columns();
        if columns.is_empty() {
            return None;
        }
        let targets = sim.probe_targets();
        let where_ = mpfv_solver::with_sim!(sim, s => {
            let t = s.probe_targets();
            s.scene()
                .probes
                .iter()
                .zip(&t)
                .map(|(p, x0)| match x0 {
                    Some(x0) => format!(
                        "the marker whose reference position {:?} m is nearest {:?} m",
                        x0.as_slice(),
                        p.at.as_slice()
                    ),
                    None => format!("the fixed point {:?} m of the mesh", p.at.as_slice()),
                })
                .collect::<Vec<_>>()
        });
        let mut r = Self {
            targets,
            rows: vec![Vec::new(); columns.len()],
            columns,
            where_,
        };
        r.record(sim);
        Some(r)
    }

    /// One row per probe at the current time.
    pub fn record(&mut self, sim: &AnySimulation) {
        let t = sim.time();
        for (rows, v) in self.rows.iter_mut().zip(sim.probe_values(&self.targets)) {
            let mut row = vec![t];
            row.extend(v);
            rows.push(row);
        }
    }

    /// Writes `<out stem>_probe_<name>.csv` beside `out` for every probe, and a chart of its
    /// first quantity against time (`<out stem>_probe_<name>_chart.svg`, `.png`); returns the
    /// CSV files.
    pub fn write(&self, scene: &Path, out: &Path) -> Result<Vec<std::path::PathBuf>, Error> {
        let stem = out
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "run".into());
        let mut files = Vec::new();
        for (((name, cols), rows), where_) in self.columns.iter().zip(&self.rows).zip(&self.where_)
        {
            let f = out.with_file_name(format!("{stem}_probe_{name}.csv"));
            let mut text = format!(
                "# probe {name} of {}: {where_}, at every output time; {}\n",
                scene.display(),
                crate::provenance::line()
            );
            text.push_str("t (s)");
            for (c, unit) in cols {
                text.push_str(&format!(",{c} ({unit})"));
            }
            text.push('\n');
            for row in rows {
                let cells: Vec<String> = row.iter().map(|x| format!("{x:e}")).collect();
                text.push_str(&cells.join(","));
                text.push('\n');
            }
            write_atomic(&f, text.as_bytes()).at(&f)?;
            self.chart(&f, name, cols, rows)?;
            files.push(f);
        }
        Ok(files)
    }
}

impl ProbeRecorder {
    /// The chart of the first quantity's columns (those sharing the first column's unit).
    fn chart(
        &self,
        csv: &Path,
        name: &str,
        cols: &[(String, &'static str)],
        rows: &[Vec<f64>],
    ) -> Result<(), Error> {
        let Some((_, unit)) = cols.first() else {
            return Ok(());
        };
        let curves = cols
            .iter()
            .enumerate()
            .take_while(|(_, (_, u))| u == unit)
            .map(|(k, (c, _))| crate::plot::Curve {
                label: c.clone(),
                points: rows
                    .iter()
                    .filter(|r| r[k + 1].is_finite())
                    .map(|r| (r[0], r[k + 1]))
                    .collect(),
                style: crate::plot::CurveStyle::Line,
            })
            .collect();
        let plot = crate::plot::XyPlot {
            title: format!("probe {name}"),
            x_label: "t (s)".into(),
            y_label: format!(
                "{} ({unit})",
                match cols[0].0.split('_').next() {
                    Some("u") => "displacement",
                    Some("v") => "velocity",
                    Some("sigma") => "stress",
                    Some("rho") => "density",
                    _ => "J",
                }
            ),
            log_y: false,
            curves,
        };
        let dir = csv.parent().unwrap_or(Path::new("."));
        // `<probe csv stem>_chart.{svg,png}` (and the chart's own data and pgfplots files).
        let stem = csv
            .file_stem()
            .map(|s| format!("{}_chart", s.to_string_lossy()))
            .unwrap_or_default();
        crate::plot::xy_plot(dir, &stem, &plot).map_err(|e| Error::Plot {
            figure: stem.clone(),
            message: e.to_string(),
        })
    }
}
