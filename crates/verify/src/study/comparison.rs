//! The "paper vs recommended" section's results (computed by [`crate::compare`]): per measure the
//! orders, finest errors and time to each error of both variants, and the largest stable Courant
//! number of each.

use serde::Serialize;

/// One measure of both variants.
#[derive(Clone, Debug, Serialize)]
pub struct MeasureComparison {
    /// Measure or functional name.
    pub measure: String,
    /// Fitted observed orders (paper, recommended).
    pub orders: [f64; 2],
    /// Relative errors on the finest level (paper, recommended).
    pub finest_errors: [f64; 2],
    /// The run-time comparison at errors below [`SPEED_ERRORS_BELOW`].
    pub speed: Vec<SpeedPoint>,
}

/// How a variant's run time to a given error was obtained from its levels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeToError {
    /// Interpolated (log–log) between the two levels whose errors bracket it.
    Interpolated,
    /// Beyond the finest level: extrapolated (log–log) from the finest two.
    Extrapolated,
    /// Already reached on the coarsest level: at most its run time.
    AtMost,
}

/// The two run times to one error.
#[derive(Clone, Debug, Serialize)]
pub struct SpeedPoint {
    /// Relative error.
    pub error: f64,
    /// Run time (s) of the paper's scheme and of the recommended one, and how each was obtained.
    pub times: [(f64, TimeToError); 2],
}

impl SpeedPoint {
    /// The recommended scheme's time over the paper's.
    pub fn ratio(&self) -> f64 {
        self.times[1].0 / self.times[0].0
    }
}

/// One run of the stability bisection.
#[derive(Clone, Debug, Serialize)]
pub struct CflRun {
    /// Courant number.
    pub cfl: f64,
    /// First measure's relative error (NaN when the run failed).
    pub error: f64,
    /// Largest total energy over the reference energy (stable: ≤ 1 + ENERGY_GROWTH_TOL).
    pub energy_ratio: f64,
    /// The solver error, if the run stopped.
    pub failure: Option<String>,
    /// Stable by the criterion.
    pub stable: bool,
}

/// The largest stable Courant number of one variant.
#[derive(Clone, Debug, Serialize)]
pub struct CflLimit {
    /// Variant name.
    pub variant: String,
    /// Largest stable C found (None: unstable at the bracket's low end).
    pub max_stable: Option<f64>,
    /// The von Neumann prediction beside it (None where the analysis does not apply).
    pub predicted: Option<f64>,
    /// Smallest unstable C tried (None: stable at the top of the bracket).
    pub min_unstable: Option<f64>,
    /// The runs, in order.
    pub runs: Vec<CflRun>,
}

/// The comparison section of a case.
#[derive(Clone, Debug, Serialize)]
pub struct ComparisonResult {
    /// The paper's variant and the recommended one.
    pub variants: [String; 2],
    /// The single-option variants that ran (each one option on top of the paper's scheme).
    pub options: Vec<String>,
    /// Per measure.
    pub measures: Vec<MeasureComparison>,
    /// Largest stable C of each (None for time studies, whose Δt is fixed).
    pub cfl: Option<[CflLimit; 2]>,
    /// The criterion, in words.
    pub cfl_criterion: String,
}

/// Whether the recommended scheme is at least as fast to an error.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Faster {
    /// At least as fast.
    Yes,
    /// Slower.
    No,
    /// Cannot tell: a time is only an upper bound (the error is above that variant's coarsest
    /// level's) and the bounds do not decide it.
    Inconclusive,
}

impl SpeedPoint {
    /// The verdict at this error.
    pub fn faster(&self) -> Faster {
        let [(_, paper), (_, recommended)] = self.times;
        let r = self.ratio();
        match (paper, recommended) {
            (TimeToError::AtMost, TimeToError::AtMost) => Faster::Inconclusive,
            (TimeToError::AtMost, _) if r > 1.0 => Faster::No,
            (TimeToError::AtMost, _) => Faster::Inconclusive,
            (_, TimeToError::AtMost) if r <= 1.0 => Faster::Yes,
            (_, TimeToError::AtMost) => Faster::Inconclusive,
            _ if r <= 1.0 => Faster::Yes,
            _ => Faster::No,
        }
    }
}

impl MeasureComparison {
    /// At least as fast at every compared error: `No` if slower at any, else `Inconclusive` if
    /// undecided at any, else `Yes`; with the point of the largest time ratio (None: no error
    /// below the threshold).
    pub fn as_fast(&self) -> Option<(Faster, &SpeedPoint)> {
        let worst = self
            .speed
            .iter()
            .max_by(|a, b| a.ratio().total_cmp(&b.ratio()))?;
        let verdicts: Vec<Faster> = self.speed.iter().map(SpeedPoint::faster).collect();
        let v = if verdicts.contains(&Faster::No) {
            Faster::No
        } else if verdicts.contains(&Faster::Inconclusive) {
            Faster::Inconclusive
        } else {
            Faster::Yes
        };
        Some((v, worst))
    }
}
