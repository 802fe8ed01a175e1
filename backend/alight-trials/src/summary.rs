//! Results of simulated landings and their statistics, in the JSON shapes `alight sim` prints.

use alight_core::Mode;
use serde::{Deserialize, Serialize};

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// The aircraft touched down and the policy reached Landed.
    Landed,
    /// The time limit passed first.
    Timeout,
    /// The aircraft hit the ground outside a landing (too fast, or not in Commit).
    Crashed,
    /// Autonomy ended by abort (pilot override, authority lost, operator).
    Aborted,
}

/// One simulated landing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    pub seed: u64,
    pub outcome: Outcome,
    /// The landing skids touch the pad at touchdown (SPEC §7's success).
    pub on_pad: bool,
    /// Horizontal distance from the pad centre to the point under the camera at touchdown, m;
    /// `None` without a touchdown.
    pub error_m: Option<f64>,
    /// Simulated seconds.
    pub sim_s: f64,
    /// Wall-clock seconds the run took.
    pub wall_s: f64,
    /// Mode changes: `[time_s, mode]`, starting with the first tick's mode.
    pub modes: Vec<(f64, Mode)>,
    /// How fast the skids and the surface under them closed at touchdown, m/s (a heaving deck
    /// adds its rise to the descent); `None` without a touchdown.
    #[serde(default)]
    pub closing_speed_mps: Option<f64>,
    /// The touchdown was hard (`alight_sim::HARD_TOUCHDOWN_CLOSING_MPS`).
    #[serde(default)]
    pub hard: bool,
}

impl RunResult {
    /// Landed with the skids on the pad.
    pub fn success(&self) -> bool {
        self.outcome == Outcome::Landed && self.on_pad
    }
}

/// Statistics over runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub n: usize,
    /// Fraction of runs that landed on the pad, [0, 1].
    pub success_rate: f64,
    /// Mean landing error over the runs that touched down, m (`None` without any).
    pub mean_error_m: Option<f64>,
    /// Sample standard deviation of the landing error, m (`None` with fewer than two).
    pub std_error_m: Option<f64>,
    /// Simulated seconds per wall-clock second over all runs.
    pub real_time_factor: f64,
    /// Touchdowns that were hard.
    #[serde(default)]
    pub hard_touchdowns: usize,
    /// The fastest closing speed at touchdown, m/s (`None` without any touchdown).
    #[serde(default)]
    pub max_closing_speed_mps: Option<f64>,
}

/// Mean and sample standard deviation (n - 1), as the paper's table reports.
pub fn mean_std(values: &[f64]) -> (Option<f64>, Option<f64>) {
    if values.is_empty() {
        return (None, None);
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    if values.len() < 2 {
        return (Some(mean), None);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (Some(mean), Some(var.sqrt()))
}

pub fn summarize(runs: &[RunResult]) -> Summary {
    let errors: Vec<f64> = runs.iter().filter_map(|r| r.error_m).collect();
    let (mean_error_m, std_error_m) = mean_std(&errors);
    let successes = runs.iter().filter(|r| r.success()).count();
    let sim: f64 = runs.iter().map(|r| r.sim_s).sum();
    let wall: f64 = runs.iter().map(|r| r.wall_s).sum();
    Summary {
        n: runs.len(),
        success_rate: if runs.is_empty() {
            0.0
        } else {
            successes as f64 / runs.len() as f64
        },
        mean_error_m,
        std_error_m,
        real_time_factor: if wall > 0.0 { sim / wall } else { 0.0 },
        hard_touchdowns: runs.iter().filter(|r| r.hard).count(),
        max_closing_speed_mps: runs
            .iter()
            .filter_map(|r| r.closing_speed_mps)
            .reduce(f64::max),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(outcome: Outcome, on_pad: bool, error_m: Option<f64>) -> RunResult {
        RunResult {
            seed: 0,
            outcome,
            on_pad,
            error_m,
            sim_s: 60.0,
            wall_s: 10.0,
            modes: vec![(0.0, Mode::StaticSearch)],
            closing_speed_mps: error_m.map(|_| 0.5),
            hard: false,
        }
    }

    #[test]
    fn summary_counts_only_on_pad_landings_as_success() {
        let runs = [
            run(Outcome::Landed, true, Some(0.1)),
            run(Outcome::Landed, false, Some(0.5)),
            run(Outcome::Timeout, false, None),
            run(Outcome::Landed, true, Some(0.3)),
        ];
        let s = summarize(&runs);
        assert_eq!(s.n, 4);
        assert_eq!(s.success_rate, 0.5);
        assert!((s.mean_error_m.unwrap_or(f64::NAN) - 0.3).abs() < 1e-12);
        assert!((s.std_error_m.unwrap_or(f64::NAN) - 0.2).abs() < 1e-12);
        assert_eq!(s.real_time_factor, 6.0);
    }

    #[test]
    fn statistics_of_few_values() {
        assert_eq!(mean_std(&[]), (None, None));
        assert_eq!(mean_std(&[2.0]), (Some(2.0), None));
        let json = serde_json::to_value(run(Outcome::Crashed, false, None)).unwrap_or_default();
        assert_eq!(json["outcome"], "crashed");
        assert_eq!(json["modes"][0][1], "static_search");
    }
}
