//! The scene's probes read from the state: a `marker` probe follows the marker whose reference
//! position was nearest its point at the start (found again by that reference position, which
//! never changes, however the markers are re-sorted); a `point` probe reads the mesh at a fixed
//! point: the multilinear velocity there, and the stress, J and density of the cell holding it
//! from a fresh transfer ([`Simulation::cell_fields`]).

use crate::mesh::Vector;
use crate::scene::{ProbeKind, ProbeQuantity, ValidProbe};

use super::Simulation;

const AXES: [&str; 3] = ["x", "y", "z"];

/// The columns a probe writes, each with its unit, after the time column.
pub fn probe_columns<const D: usize>(probe: &ValidProbe<D>) -> Vec<(String, &'static str)> {
    let mut out = Vec::new();
    for q in &probe.quantities {
        match q {
            ProbeQuantity::Displacement => {
                out.extend((0..D).map(|d| (format!("u_{}", AXES[d]), "m")));
            }
            ProbeQuantity::Velocity => {
                out.extend((0..D).map(|d| (format!("v_{}", AXES[d]), "m/s")));
            }
            ProbeQuantity::Stress => {
                for i in 0..D {
                    for j in i..D {
                        out.push((format!("sigma_{}{}", AXES[i], AXES[j]), "Pa"));
                    }
                }
            }
            ProbeQuantity::J => out.push(("J".into(), "1")),
            ProbeQuantity::Density => out.push(("rho".into(), "kg/m^3")),
        }
    }
    out
}

impl<const D: usize> Simulation<D> {
    /// The reference position of the marker each marker probe follows (`None` for a point
    /// probe, or when no marker exists): the marker nearest the probe's point now (call at the
    /// start).
    pub fn probe_targets(&self) -> Vec<Option<Vector<D>>> {
        let m = &self.state.markers;
        self.setup
            .scene
            .probes
            .iter()
            .map(|p| match p.kind {
                ProbeKind::Point => None,
                ProbeKind::Marker => (0..m.len())
                    .min_by(|&a, &b| {
                        let da = (m.X[a] - p.at).norm_squared();
                        let db = (m.X[b] - p.at).norm_squared();
                        da.total_cmp(&db).then(
                            // Ties: the lexicographically smallest reference position, so
                            // that the choice does not depend on the markers' order.
                            (0..D)
                                .map(|d| m.X[a][d].total_cmp(&m.X[b][d]))
                                .find(|o| o.is_ne())
                                .unwrap_or(std::cmp::Ordering::Equal),
                        )
                    })
                    .map(|i| m.X[i]),
            })
            .collect()
    }

    /// Every probe's values now, in the order of [`probe_columns`]; NaN where the followed
    /// marker has left the domain.
    pub fn probe_values(&self, targets: &[Option<Vector<D>>]) -> Vec<Vec<f64>> {
        let probes = &self.setup.scene.probes;
        let needs_cells = probes.iter().any(|p| {
            p.kind == ProbeKind::Point && p.quantities.iter().any(|q| *q != ProbeQuantity::Velocity)
        });
        let cells = needs_cells.then(|| self.cell_fields());
        let m = &self.state.markers;
        let mesh = &self.setup.mesh;
        probes
            .iter()
            .zip(targets)
            .map(|(p, target)| {
                let mut row = Vec::new();
                match p.kind {
                    ProbeKind::Marker => {
                        let i = target.and_then(|x0| (0..m.len()).find(|&i| m.X[i] == x0));
                        for q in &p.quantities {
                            let n = probe_width::<D>(*q);
                            let Some(i) = i else {
                                row.extend(std::iter::repeat_n(f64::NAN, n));
                                continue;
                            };
                            match q {
                                ProbeQuantity::Displacement => {
                                    row.extend((m.x[i] - m.X[i]).iter().copied())
                                }
                                ProbeQuantity::Velocity => row.extend(
                                    crate::marker_update::interpolate(mesh, &self.state.v, &m.x[i])
                                        .iter()
                                        .copied(),
                                ),
                                ProbeQuantity::Stress => push_sym(&mut row, &m.sigma[i]),
                                ProbeQuantity::J => row.push(m.F[i].determinant()),
                                ProbeQuantity::Density => row.push(m.rho[i]),
                            }
                        }
                    }
                    ProbeKind::Point => {
                        let k = cells.as_ref().map(|c| {
                            (0..c.x.len())
                                .min_by(|&a, &b| {
                                    (c.x[a] - p.at)
                                        .norm_squared()
                                        .total_cmp(&(c.x[b] - p.at).norm_squared())
                                })
                                .unwrap_or(0)
                        });
                        for q in &p.quantities {
                            match (q, cells.as_ref(), k) {
                                (ProbeQuantity::Velocity, _, _) => row.extend(
                                    crate::marker_update::interpolate(mesh, &self.state.v, &p.at)
                                        .iter()
                                        .copied(),
                                ),
                                (ProbeQuantity::Stress, Some(c), Some(k)) => {
                                    push_sym(&mut row, &c.sigma[k])
                                }
                                (ProbeQuantity::J, Some(c), Some(k)) => row.push(c.j[k]),
                                (ProbeQuantity::Density, Some(c), Some(k)) => row.push(c.rho[k]),
                                (q, _, _) => {
                                    row.extend(std::iter::repeat_n(f64::NAN, probe_width::<D>(*q)))
                                }
                            }
                        }
                    }
                }
                row
            })
            .collect()
    }
}

/// Columns of one quantity.
fn probe_width<const D: usize>(q: ProbeQuantity) -> usize {
    match q {
        ProbeQuantity::Displacement | ProbeQuantity::Velocity => D,
        ProbeQuantity::Stress => D * (D + 1) / 2,
        ProbeQuantity::J | ProbeQuantity::Density => 1,
    }
}

/// The upper triangle of a symmetric tensor, row by row.
fn push_sym<const D: usize>(row: &mut Vec<f64>, s: &crate::mesh::Tensor<D>) {
    for i in 0..D {
        for j in i..D {
            row.push(s[(i, j)]);
        }
    }
}
