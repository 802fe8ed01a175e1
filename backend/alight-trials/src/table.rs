//! The paper's experiment design (SPEC §7) in the simulator: 11 visual, 5 active IR and 10
//! passive IR landings from starts drawn (seeded) within the paper's ranges, wind under 5 m/s,
//! summarized per pad type and over all, beside the paper's own table.

use crate::parallel::{run_jobs, Shard};
use crate::run::{run_scenario, Setup, TrialError};
use crate::summary::{mean_std, RunResult};
use alight_core::CameraRig;
use alight_sim::{Conditions, Scenario};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The three pad types of the paper's table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PadType {
    Visual,
    ActiveIr,
    PassiveIr,
}

impl PadType {
    pub const ALL: [PadType; 3] = [PadType::Visual, PadType::ActiveIr, PadType::PassiveIr];

    pub fn as_str(self) -> &'static str {
        match self {
            PadType::Visual => "visual",
            PadType::ActiveIr => "active_ir",
            PadType::PassiveIr => "passive_ir",
        }
    }

    /// The paper's design for this type: number of landings, largest start altitude and
    /// distance (m), and the smallest ones alight draws from.
    pub fn design(self) -> Design {
        match self {
            PadType::Visual => Design {
                n: 11,
                max_alt_m: 102.0,
                max_dist_m: 168.0,
                min_alt_m: 10.0,
                min_dist_m: 10.0,
            },
            PadType::ActiveIr => Design {
                n: 5,
                max_alt_m: 15.0,
                max_dist_m: 15.0,
                min_alt_m: 7.0,
                min_dist_m: 3.0,
            },
            PadType::PassiveIr => Design {
                n: 10,
                max_alt_m: 15.0,
                max_dist_m: 14.0,
                min_alt_m: 7.0,
                min_dist_m: 3.0,
            },
        }
    }
}

/// How many landings of one type, from which range of starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Design {
    pub n: usize,
    pub max_alt_m: f64,
    pub max_dist_m: f64,
    pub min_alt_m: f64,
    pub min_dist_m: f64,
}

/// The H20T zoom sensor's reported range (SPEC §2) for the drawn starting zoom.
const ZOOM_MIN: f64 = 2.0;
const ZOOM_MAX: f64 = 23.0;

/// Largest angle from nadir of a drawn start, degrees (the paper's 168 m / 102 m: 58.7).
const MAX_START_FROM_NADIR_DEG: f64 = 60.0;

/// Largest mean wind plus gust, m/s (SPEC §7: wind < 5 m/s).
const WIND_MAX_MPS: f64 = 4.9;

/// How roughly an operator sets up a start under `realistic` conditions: the heading is off
/// the base's by a normal error of this standard deviation (clamped to three of them), deg...
const OPERATOR_HEADING_SD_DEG: f64 = 10.0;
/// ...the gimbal puts the pad anywhere in this central share of each half field of view (the
/// operator sees the pad on screen and arms; nobody centres it to the pixel)...
const OPERATOR_AIM_SHARE: f64 = 0.4;
/// ...and the zoom is the one that keeps the pad's size, off by a factor in this range (set by
/// eye on the live view).
const OPERATOR_ZOOM_FACTOR: (f64, f64) = (0.7, 1.3);

/// The scenarios of one type: the first starts at the paper's largest altitude and distance,
/// the rest are drawn uniformly within the design's ranges; the bearing and the pad's yaw are
/// random, and the wind (mean plus gust) stays under 5 m/s. As in the paper's flights, each
/// starts with the camera on the pad. Under `ideal` conditions that set-up is exact: the
/// heading keeps the base's offset from the bearing, the gimbal points at the pad, and the zoom
/// sensor's factor scales with the range from the base's (the pad keeps its size in the
/// frame). Under `realistic` conditions an operator sets it up: the heading is off by a normal
/// error, the gimbal is only roughly aimed (the pad somewhere in the central part of the view
/// of the world's data-sheet camera), and the zoom is set by eye. Deterministic in `seed`.
pub fn draw_scenarios(base: &Scenario, kind: PadType, seed: u64) -> Vec<Scenario> {
    let design = kind.design();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (kind as u64).wrapping_mul(0x9E37_79B9));
    // The operator's errors come from a stream of their own, so the design's draws are the same
    // under either conditions.
    let mut operator = ChaCha8Rng::seed_from_u64(
        seed ^ (kind as u64).wrapping_mul(0x9E37_79B9) ^ 0x6f70_6572_6174_6f72,
    );
    let heading_offset = base.start.heading_deg - base.start.bearing_deg;
    let base_range = base.start.distance_m.hypot(base.start.altitude_m);
    let zoom_range = (ZOOM_MIN, ZOOM_MAX);
    (0..design.n)
        .map(|i| {
            let mut s = base.with_seed(rng.random());
            s.name = format!("{}-{}", kind.as_str(), i + 1);
            if i == 0 {
                s.start.altitude_m = design.max_alt_m;
                s.start.distance_m = design.max_dist_m;
            } else {
                s.start.distance_m = rng.random_range(design.min_dist_m..=design.max_dist_m);
                // No flatter than the paper's largest start (58.7 deg from nadir): a pad near
                // the horizon is foreshortened to a sliver no detector reads.
                let lowest = (s.start.distance_m / MAX_START_FROM_NADIR_DEG.to_radians().tan())
                    .clamp(design.min_alt_m, design.max_alt_m);
                s.start.altitude_m = rng.random_range(lowest..=design.max_alt_m);
            }
            s.start.bearing_deg = rng.random_range(0.0..360.0);
            s.start.heading_deg = s.start.bearing_deg + heading_offset;
            s.pad.yaw_deg = rng.random_range(0.0..360.0);
            // Looking at the pad: DJI pitch -90 is straight down.
            let from_nadir = s.start.distance_m.atan2(s.start.altitude_m).to_degrees();
            s.start.gimbal_pitch_deg = from_nadir - 90.0;
            s.start.gimbal_yaw_deg = 0.0;
            let range = s.start.distance_m.hypot(s.start.altitude_m);
            s.zoom = (base.zoom * range / base_range).clamp(zoom_range.0, zoom_range.1);
            if base.conditions == Conditions::Realistic {
                operator_set_up(&mut s, &mut operator);
            }
            let total = rng.random_range(0.0..WIND_MAX_MPS);
            let gust_share = rng.random_range(0.0..0.5);
            s.wind.mean_mps = total * (1.0 - gust_share);
            s.wind.gust_max_mps = total * gust_share;
            s.wind.direction_deg = rng.random_range(0.0..360.0);
            s
        })
        .collect()
}

/// A start as an operator sets it up (see [`draw_scenarios`]), from the exact set-up in `s`.
fn operator_set_up(s: &mut Scenario, rng: &mut ChaCha8Rng) {
    let sd = OPERATOR_HEADING_SD_DEG;
    let heading_error = (sd * alight_sim::world::standard_normal(rng)).clamp(-3.0 * sd, 3.0 * sd);
    s.start.heading_deg = alight_core::angle::wrap_deg(s.start.heading_deg + heading_error);
    s.zoom = (s.zoom * rng.random_range(OPERATOR_ZOOM_FACTOR.0..=OPERATOR_ZOOM_FACTOR.1))
        .clamp(ZOOM_MIN, ZOOM_MAX);
    // The data sheet's field of view of the starting sensor: the world's camera, not alight's
    // configuration (an aim error is a share of it, so its precision does not matter).
    let rig = CameraRig::h20t();
    let (fov_u, fov_v) = rig.sensor(s.sensor).fov_deg(s.zoom);
    let share = OPERATOR_AIM_SHARE;
    let yaw_error = rng.random_range(-share..=share) * fov_u / 2.0;
    let pitch_error = rng.random_range(-share..=share) * fov_v / 2.0;
    // The gimbal turned so the pad sits off the centre by those angles; the operator's heading
    // error is taken up by the gimbal's yaw (they aim the camera, not the airframe).
    s.start.gimbal_yaw_deg = alight_core::angle::wrap_deg(-heading_error + yaw_error);
    s.start.gimbal_pitch_deg = (s.start.gimbal_pitch_deg + pitch_error).clamp(-120.0, 30.0);
}

/// One row of the table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TableRow {
    /// `visual`, `active_ir`, `passive_ir` or `all`.
    #[serde(rename = "type")]
    pub kind: String,
    pub n: usize,
    pub success_rate: f64,
    pub mean_error_m: Option<f64>,
    pub std_error_m: Option<f64>,
    pub max_alt_m: f64,
    pub max_dist_m: f64,
}

/// alight's rows and the paper's (SPEC §7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table {
    pub rows: Vec<TableRow>,
    pub paper: Vec<TableRow>,
}

/// A run with the start it flew from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TableRun {
    /// Its place in the batch (table repeat, then pad type, then draw): the key that joins
    /// shards.
    pub index: usize,
    #[serde(rename = "type")]
    pub kind: PadType,
    pub altitude_m: f64,
    pub distance_m: f64,
    pub result: RunResult,
}

/// The row over `runs`.
pub fn row(kind: &str, runs: &[&TableRun]) -> TableRow {
    let errors: Vec<f64> = runs.iter().filter_map(|r| r.result.error_m).collect();
    let (mean_error_m, std_error_m) = mean_std(&errors);
    let ok = runs.iter().filter(|r| r.result.success()).count();
    TableRow {
        kind: kind.to_string(),
        n: runs.len(),
        success_rate: if runs.is_empty() {
            0.0
        } else {
            ok as f64 / runs.len() as f64
        },
        mean_error_m,
        std_error_m,
        max_alt_m: runs.iter().map(|r| r.altitude_m).fold(0.0, f64::max),
        max_dist_m: runs.iter().map(|r| r.distance_m).fold(0.0, f64::max),
    }
}

/// Rows per type, then `all`.
pub fn table(runs: &[TableRun]) -> Table {
    let mut rows: Vec<TableRow> = PadType::ALL
        .iter()
        .map(|k| {
            let of: Vec<&TableRun> = runs.iter().filter(|r| r.kind == *k).collect();
            row(k.as_str(), &of)
        })
        .collect();
    rows.push(row("all", &runs.iter().collect::<Vec<_>>()));
    Table {
        rows,
        paper: paper_rows(),
    }
}

/// SPEC §7: 26 real landings, all successful.
pub fn paper_rows() -> Vec<TableRow> {
    let r = |kind: &str, mean, std, n, alt, dist| TableRow {
        kind: kind.to_string(),
        n,
        success_rate: 1.0,
        mean_error_m: Some(mean),
        std_error_m: Some(std),
        max_alt_m: alt,
        max_dist_m: dist,
    };
    vec![
        r("visual", 0.16, 0.10, 11, 102.0, 168.0),
        r("active_ir", 0.14, 0.14, 5, 15.0, 15.0),
        r("passive_ir", 0.26, 0.17, 10, 15.0, 14.0),
        r("all", 0.19, 0.14, 26, 102.0, 168.0),
    ]
}

/// The table as text, alight's figures beside the paper's.
pub fn render_text(t: &Table) -> String {
    let fmt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.2}"));
    let mut out = String::from(
        "type        |  n | success | mean err m | std m | max alt m | max dist m || paper: n  mean  std  alt  dist\n",
    );
    for (a, p) in t.rows.iter().zip(&t.paper) {
        out.push_str(&format!(
            "{:<11} | {:>2} | {:>6.0} % | {:>10} | {:>5} | {:>9.0} | {:>10.0} || {:>8} {:>5} {:>4} {:>4.0} {:>5.0}\n",
            a.kind,
            a.n,
            a.success_rate * 100.0,
            fmt(a.mean_error_m),
            fmt(a.std_error_m),
            a.max_alt_m,
            a.max_dist_m,
            p.n,
            fmt(p.mean_error_m),
            fmt(p.std_error_m),
            p.max_alt_m,
            p.max_dist_m,
        ));
    }
    out
}

/// The base scenario of each pad type (the presets at the paper's largest starts).
#[derive(Debug, Clone)]
pub struct TableBases {
    pub visual: Scenario,
    pub active_ir: Scenario,
    pub passive_ir: Scenario,
}

impl TableBases {
    fn of(&self, kind: PadType) -> &Scenario {
        match kind {
            PadType::Visual => &self.visual,
            PadType::ActiveIr => &self.active_ir,
            PadType::PassiveIr => &self.passive_ir,
        }
    }
}

/// How a batch of landings runs: on how many threads, and which slice of it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Batch {
    pub workers: usize,
    pub shard: Shard,
}

impl Default for Batch {
    fn default() -> Self {
        Batch {
            workers: 1,
            shard: Shard::ALL,
        }
    }
}

/// The landings of `repeats` tables, drawn from `seed`, `seed + 1`, ...: each table's 26 in
/// the order of [`PadType::ALL`]. A landing's index in this list is its [`TableRun::index`].
pub fn table_scenarios(bases: &TableBases, seed: u64, repeats: u64) -> Vec<(PadType, Scenario)> {
    (0..repeats)
        .flat_map(|r| {
            PadType::ALL.into_iter().flat_map(move |kind| {
                draw_scenarios(bases.of(kind), kind, seed.wrapping_add(r))
                    .into_iter()
                    .map(move |s| (kind, s))
            })
        })
        .collect()
}

/// Run the paper's 26 landings `repeats` times (drawn from `seed`, `seed + 1`, ...), or the
/// batch's shard of them, on the batch's workers, calling `progress` after each in index
/// order. With `log_dir`, each landing's ticks go to `DIR/<type>-<k>-seed<seed>.jsonl` (see
/// [`run_scenario`]), so a table's failure can be read without redrawing its start.
pub fn run_table(
    bases: &TableBases,
    setup: &Setup,
    seed: u64,
    repeats: u64,
    batch: Batch,
    log_dir: Option<&Path>,
    mut progress: impl FnMut(&TableRun),
) -> Result<(Table, Vec<TableRun>), TrialError> {
    let scenarios = table_scenarios(bases, seed, repeats);
    let jobs = batch.shard.jobs(scenarios.len());
    let runs = run_jobs(
        &jobs,
        batch.workers,
        |i| {
            let (kind, s) = &scenarios[i];
            let result = run_scenario(s, setup, s.seed, log_dir)?;
            Ok::<_, TrialError>(TableRun {
                index: i,
                kind: *kind,
                altitude_m: s.start.altitude_m,
                distance_m: s.start.distance_m,
                result,
            })
        },
        |_, run| progress(run),
    )?;
    let runs: Vec<TableRun> = runs.into_iter().map(|(_, r)| r).collect();
    Ok((table(&runs), runs))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base(name: &str) -> Scenario {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../config/scenarios")
            .join(name);
        Scenario::load(&path).expect("preset is valid")
    }

    #[test]
    fn draws_follow_the_paper_design_and_are_deterministic() {
        for (kind, file) in [
            (PadType::Visual, "visual-168m.toml"),
            (PadType::ActiveIr, "active-ir-15m.toml"),
            (PadType::PassiveIr, "passive-ir-14m.toml"),
        ] {
            let d = kind.design();
            let runs = draw_scenarios(&base(file), kind, 1);
            assert_eq!(runs.len(), d.n);
            assert_eq!(
                (runs[0].start.altitude_m, runs[0].start.distance_m),
                (d.max_alt_m, d.max_dist_m)
            );
            for s in &runs {
                assert!((d.min_alt_m..=d.max_alt_m).contains(&s.start.altitude_m));
                let from_nadir = s.start.distance_m.atan2(s.start.altitude_m).to_degrees();
                assert!(from_nadir <= 60.0 + 1e-9 || s.start.altitude_m == d.max_alt_m);
                assert!((d.min_dist_m..=d.max_dist_m).contains(&s.start.distance_m));
                assert!(s.wind.mean_mps + s.wind.gust_max_mps < 5.0);
            }
            let again = draw_scenarios(&base(file), kind, 1);
            assert_eq!(runs, again);
            assert_ne!(runs, draw_scenarios(&base(file), kind, 2));
        }
    }

    #[test]
    fn realistic_starts_are_set_up_by_an_operator_with_the_pad_in_view() {
        let ideal = base("visual-168m.toml");
        let realistic = Scenario::load_in(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/scenarios/visual-168m.toml"),
            Some(Conditions::Realistic),
        )
        .expect("preset is valid");
        let exact = draw_scenarios(&ideal, PadType::Visual, 3);
        let set_up = draw_scenarios(&realistic, PadType::Visual, 3);
        let rig = CameraRig::h20t();
        let mut headings_differ = 0;
        for (e, r) in exact.iter().zip(&set_up) {
            // The same design: distance, altitude, bearing, pad yaw.
            assert_eq!(
                (
                    e.start.distance_m,
                    e.start.altitude_m,
                    e.start.bearing_deg,
                    e.pad.yaw_deg
                ),
                (
                    r.start.distance_m,
                    r.start.altitude_m,
                    r.start.bearing_deg,
                    r.pad.yaw_deg
                )
            );
            if (e.start.heading_deg - r.start.heading_deg).abs() > 0.5 {
                headings_differ += 1;
            }
            let (ratio_lo, ratio_hi) = OPERATOR_ZOOM_FACTOR;
            let ratio = r.zoom / e.zoom;
            assert!(
                (ratio_lo - 1e-9..=ratio_hi + 1e-9).contains(&ratio)
                    || r.zoom == ZOOM_MIN
                    || r.zoom == ZOOM_MAX,
                "{ratio}"
            );
            // The camera's axis against the true direction to the pad: inside the central share
            // of the view on each axis.
            let yaw_axis = r.start.heading_deg + r.start.gimbal_yaw_deg;
            let yaw_off = alight_core::angle::wrap_deg(yaw_axis - r.start.bearing_deg);
            let pitch_off = r.start.gimbal_pitch_deg - e.start.gimbal_pitch_deg;
            let (fov_u, fov_v) = rig.sensor(r.sensor).fov_deg(r.zoom);
            assert!(
                yaw_off.abs() <= OPERATOR_AIM_SHARE * fov_u / 2.0 + 1e-9,
                "{yaw_off}"
            );
            assert!(
                pitch_off.abs() <= OPERATOR_AIM_SHARE * fov_v / 2.0 + 1e-9,
                "{pitch_off}"
            );
        }
        assert!(headings_differ >= exact.len() / 2, "{headings_differ}");
        assert_eq!(set_up, draw_scenarios(&realistic, PadType::Visual, 3));
    }

    #[test]
    fn rows_summarize_each_type_and_all() {
        let run = |kind, alt, dist, error: f64| TableRun {
            index: 0,
            kind,
            altitude_m: alt,
            distance_m: dist,
            result: RunResult {
                seed: 0,
                outcome: crate::Outcome::Landed,
                on_pad: true,
                error_m: Some(error),
                sim_s: 1.0,
                wall_s: 1.0,
                modes: Vec::new(),
                closing_speed_mps: Some(0.6),
                hard: false,
            },
        };
        let t = table(&[
            run(PadType::Visual, 102.0, 168.0, 0.1),
            run(PadType::Visual, 50.0, 20.0, 0.3),
            run(PadType::PassiveIr, 15.0, 14.0, 0.2),
        ]);
        let kinds: Vec<&str> = t.rows.iter().map(|r| r.kind.as_str()).collect();
        assert_eq!(kinds, ["visual", "active_ir", "passive_ir", "all"]);
        assert_eq!(t.rows[0].n, 2);
        assert!((t.rows[0].mean_error_m.unwrap_or(0.0) - 0.2).abs() < 1e-12);
        assert_eq!(t.rows[1].n, 0);
        assert_eq!(
            (t.rows[3].n, t.rows[3].max_alt_m, t.rows[3].max_dist_m),
            (3, 102.0, 168.0)
        );
        assert_eq!(t.paper[3].n, 26);
        let json = serde_json::to_value(&t).unwrap_or_default();
        assert_eq!(json["rows"][0]["type"], "visual");
        assert!(render_text(&t).contains("passive_ir"));
    }
}
