//! The long runs' figures: energy, amplitude and phase per period.

use super::cantilever::CantileverRun;
use super::wave::{ImprovedWave, PaperWave, WaveSetup};
use super::Window;
use mpfv_verify::error::Drawn;
use mpfv_verify::plot::{Curve, CurveStyle, XyPlot};
use mpfv_verify::Error;

pub(super) fn energy_plot(
    dir: &std::path::Path,
    setup: &WaveSetup,
    wave: &PaperWave,
    imp: &ImprovedWave,
    cant: &CantileverRun,
) -> Result<(), Error> {
    let wave_pred: Vec<(f64, f64)> = wave
        .e_ratio
        .iter()
        .map(|&(p, _)| {
            (
                p,
                wave.g
                    .norm()
                    .powf(2.0 * (p * setup.period - wave.t_first) / wave.dt),
            )
        })
        .collect();
    mpfv_verify::plot::xy_plot(
        dir,
        "energy",
        &XyPlot {
            title: format!(
                "Energy over {} wave periods and {} beam periods",
                setup.n_wave, cant.n_cant
            ),
            x_label: "periods".into(),
            y_label: "energy / first sample (wave); 1 + change / max mechanical (beam)".into(),
            log_y: true,
            curves: vec![
                Curve {
                    label: "standing wave".into(),
                    points: wave.e_ratio.clone(),
                    style: CurveStyle::Line,
                },
                Curve {
                    label: "standing wave, von Neumann".into(),
                    points: wave_pred,
                    style: CurveStyle::Dashed,
                },
                Curve {
                    label: "standing wave, improved options".into(),
                    points: imp.e_ratio.clone(),
                    style: CurveStyle::Line,
                },
                Curve {
                    label: cant.label.clone(),
                    points: cant.drift.iter().map(|&(p, d)| (p, 1.0 + d)).collect(),
                    style: CurveStyle::Line,
                },
            ],
        },
    )
    .figure("energy")
}

/// (window centre in periods, amplitude / scale) of every window.
fn amplitudes(w: &[Window], scale: f64) -> Vec<(f64, f64)> {
    w.iter()
        .map(|x| (x.periods + 0.5, x.amplitude / scale))
        .collect()
}

pub(super) fn amplitude_plot(
    dir: &std::path::Path,
    setup: &WaveSetup,
    wave: &PaperWave,
    imp: &ImprovedWave,
    cant: &CantileverRun,
) -> Result<(), Error> {
    mpfv_verify::plot::xy_plot(
        dir,
        "amplitude",
        &XyPlot {
            title: "Amplitude per period (least-squares fit over each period)".into(),
            x_label: "periods".into(),
            y_label: "amplitude / exact (wave), / FE static deflection (beam)".into(),
            log_y: true,
            curves: vec![
                Curve {
                    label: "standing wave".into(),
                    points: amplitudes(&wave.windows, setup.amplitude),
                    style: CurveStyle::LineDots,
                },
                Curve {
                    label: "standing wave, von Neumann".into(),
                    points: wave
                        .windows
                        .iter()
                        .map(|x| {
                            (
                                x.periods + 0.5,
                                wave.g
                                    .norm()
                                    .powf((x.periods + 0.5) * wave.steps_per_period),
                            )
                        })
                        .collect(),
                    style: CurveStyle::Dashed,
                },
                Curve {
                    label: "standing wave, improved options".into(),
                    points: amplitudes(&imp.windows, setup.amplitude),
                    style: CurveStyle::LineDots,
                },
                Curve {
                    label: cant.label.clone(),
                    points: amplitudes(&cant.windows, cant.static_tip),
                    style: CurveStyle::LineDots,
                },
            ],
        },
    )
    .figure("amplitude")
}

pub(super) fn phase_plot(
    dir: &std::path::Path,
    wave: &PaperWave,
    imp: &ImprovedWave,
    cant: &CantileverRun,
) -> Result<(), Error> {
    let c0 = cant.windows.first().map(|w| w.phase_deg).unwrap_or(0.0);
    mpfv_verify::plot::xy_plot(
        dir,
        "phase",
        &XyPlot {
            title: "Phase error per period".into(),
            x_label: "periods".into(),
            y_label: "phase error (degrees)".into(),
            log_y: false,
            curves: vec![
                Curve {
                    label: "standing wave (against exact)".into(),
                    points: wave
                        .windows
                        .iter()
                        .map(|x| (x.periods + 0.5, x.phase_deg))
                        .collect(),
                    style: CurveStyle::LineDots,
                },
                Curve {
                    label: "standing wave, von Neumann".into(),
                    points: wave
                        .windows
                        .iter()
                        .map(|x| (x.periods + 0.5, wave.phase_pred(x.periods + 0.5)))
                        .collect(),
                    style: CurveStyle::Dashed,
                },
                Curve {
                    label: "standing wave, improved options".into(),
                    points: imp
                        .windows
                        .iter()
                        .map(|x| (x.periods + 0.5, x.phase_deg))
                        .collect(),
                    style: CurveStyle::LineDots,
                },
                Curve {
                    label: format!("{} (against FE period, from its first period)", cant.label),
                    points: cant
                        .windows
                        .iter()
                        .map(|x| (x.periods + 0.5, x.phase_deg - c0))
                        .collect(),
                    style: CurveStyle::LineDots,
                },
            ],
        },
    )
    .figure("phase")
}
