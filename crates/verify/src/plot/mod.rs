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
        crate::files::write_via_temp(&$dir.join(format!("{}.svg", $stem)), |path| {
            let $root = SVGBackend::new(path, SIZE).into_drawing_area();
            $draw?;
            Ok::<(), Box<dyn Error>>(())
        })?;
        crate::files::write_via_temp(&$dir.join(format!("{}.png", $stem)), |path| {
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

mod case;
mod convergence;
pub mod data;
mod fields;
mod xy;

pub use case::case_plots;
use convergence::loglog;
pub use convergence::{loglog_plot, work_series};
use fields::{history, profile, profiles_in_time, shape};
pub use xy::{xy_plot, Curve, CurveStyle, XyPlot};
