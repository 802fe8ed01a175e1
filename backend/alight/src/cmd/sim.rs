//! `alight sim`: headless simulated landings, lock-step and as fast as the machine allows, and
//! many of them, across cores and machines.
//!
//! - `alight sim SCENARIO.toml [--runs N] [--seed S]` flies the scenario N times (seeds S,
//!   S+1, ...; S defaults to the scenario's seed) and prints each run and a summary.
//! - `alight sim --table [--runs R]` runs the paper's experiment design (R tables drawn from
//!   seeds S, S+1, ...; S defaults to 1) and prints alight's table beside the paper's.
//! - Both run their landings on `--jobs` threads (default: one per core; each landing is
//!   deterministic in its seed, so the results do not depend on the count) and `--shard K/N`
//!   runs only landings K-1, K-1+N, ... so that a batch can be spread over machines.
//! - `alight sim merge FILES...` joins the `--json` outputs of a batch's shards into the output
//!   the unsharded batch prints (only the wall-clock figures differ).
//!
//! `--conditions ideal|realistic` picks the world's defaults for the realism keys a scenario
//! leaves unset. Configuration, scenario and merge-input errors go to stderr with file, key and
//! reason, exit code 2.

use alight_config::Config;
use alight_core::Mode;
use alight_onboard::mavlink_sim::Flown;
use alight_sim::{Conditions, Scenario};
use alight_trials::parallel::{default_workers, run_jobs};
use alight_trials::table::{render_text, table, Table, TableBases};
use alight_trials::{
    run_scenario, run_table, summarize, Batch, RunResult, Setup, Shard, Summary, TableRun,
    TrialError,
};
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Exit code for an invalid configuration, scenario or merge input.
const EXIT_INVALID_INPUT: u8 = 2;

/// The presets the table's draws start from, in the scenarios directory.
const TABLE_PRESETS: [&str; 3] = [
    "visual-168m.toml",
    "active-ir-15m.toml",
    "passive-ir-14m.toml",
];

#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Args {
    #[command(subcommand)]
    pub command: Option<SimCommand>,
    /// The scenario file (see config/scenarios/README.md).
    #[arg(
        required_unless_present_any = ["table", "calibration_views"],
        conflicts_with = "table"
    )]
    pub scenario: Option<PathBuf>,
    /// Run the paper's experiment design (11 visual, 5 active IR, 10 passive IR landings).
    #[arg(long)]
    pub table: bool,
    /// Number of runs, seeds S, S+1, ... (with --table: the number of tables).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=10_000))]
    pub runs: u64,
    /// First seed (default: the scenario's own; for --table: 1).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Write each run's per-tick records (with the true pose) as JSON lines into DIR.
    #[arg(long, value_name = "DIR")]
    pub log: Option<PathBuf>,
    /// The service configuration file.
    #[arg(long, default_value = "config/alight.toml")]
    pub config: PathBuf,
    /// Detector runs per second at most, in simulated time (the flight-tested Pi 4: about 7).
    #[arg(long, default_value_t = alight_trials::run::DEFAULT_DETECTION_RATE_HZ)]
    pub detect_hz: f64,
    /// Where --table finds its base presets.
    #[arg(long, default_value = "config/scenarios")]
    pub scenarios: PathBuf,
    /// The world's defaults for every realism key a scenario leaves unset: `ideal` (alight's
    /// own camera model, no latency, clean frames) or `realistic` (see
    /// config/scenarios/README.md). Default: the scenario's own `conditions` (ideal unless set;
    /// for --table: ideal).
    #[arg(long)]
    pub conditions: Option<Conditions>,
    /// Landings flown at once, each on its own thread (default: one per core).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
    pub jobs: Option<u64>,
    /// Fly only shard K of N of the batch (landings K-1, K-1+N, ...); join the shards' --json
    /// outputs with `alight sim merge`.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<Shard>,
    /// Instead of flying: render views of a chessboard calibration target (9x6 inner corners,
    /// 100 mm squares) through the world's camera (the configured camera, --conditions) into
    /// DIR as PNG files, or into a clip (a path ending in .mp4, .mkv, .h264, ...: H.264, each
    /// view held for a second), to calibrate the simulated camera with `alight calibrate` as a
    /// real one is (a heated board for IR; the zoom sensor at its lowest factor unless --zoom).
    #[arg(
        long,
        value_name = "DIR|CLIP",
        requires = "sensor",
        conflicts_with_all = ["table", "scenario"]
    )]
    pub calibration_views: Option<PathBuf>,
    /// The sensor of --calibration-views.
    #[arg(long, value_enum)]
    pub sensor: Option<super::calibrate::SensorArg>,
    /// The zoom factor of --calibration-views (zoom sensor; default its lowest).
    #[arg(long, requires = "calibration_views")]
    pub zoom: Option<f64>,
    /// What flies the scenario: `sim`, the simulator in lock-step (default), or `mavlink`, the
    /// simulated ArduCopter on loopback UDP with alight's MAVLink backend on the other end and
    /// the loop on the wall clock (a scenario's runs, or the table's landings, one after
    /// another).
    #[arg(long, value_enum, default_value_t = SimVehicle::Sim, conflicts_with_all = ["calibration_views"])]
    pub vehicle: SimVehicle,
    /// --vehicle mavlink: world seconds per wall second, (0, 8].
    #[arg(long, default_value_t = 2.0)]
    pub time_scale: f64,
    /// Fly the scenario, whose pad moves (`[pad.motion]`), at each of these pad speeds, m/s
    /// (comma-separated, each in [0, 15]), --runs landings each, and print success and error per
    /// speed.
    #[arg(
        long,
        value_name = "SPEEDS",
        value_delimiter = ',',
        requires = "scenario",
        conflicts_with_all = ["table", "calibration_views", "shard"]
    )]
    pub sweep: Option<Vec<f64>>,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SimVehicle {
    Sim,
    Mavlink,
}

#[derive(clap::Subcommand)]
pub enum SimCommand {
    /// Join the --json outputs of a batch's shards into the output of the whole batch.
    Merge {
        /// The shards' JSON outputs (one per file, all shards of one batch).
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
}

/// `--json` of a scenario's runs.
#[derive(Debug, Serialize, Deserialize, PartialEq)]
pub struct ScenarioOutput {
    pub scenario: String,
    pub conditions: Conditions,
    /// The seed of the batch's first run.
    pub first_seed: u64,
    /// Runs in the whole batch.
    pub runs_total: u64,
    /// The slice this output holds; `None` for a whole batch.
    pub shard: Option<Shard>,
    pub runs: Vec<RunResult>,
    pub summary: Summary,
}

/// `--json` of the table: its rows, the runs, and the conditions they were flown in.
#[derive(Debug, Serialize, Deserialize, PartialEq)]
pub struct TableOutput {
    pub conditions: Conditions,
    /// The seed of the first table's draws.
    pub seed: u64,
    /// Tables drawn (seeds `seed`, `seed + 1`, ...).
    pub repeats: u64,
    /// Landings in the whole batch.
    pub landings_total: usize,
    pub shard: Option<Shard>,
    pub runs: Vec<TableRun>,
    #[serde(flatten)]
    pub table: Table,
}

/// Either output, as `merge` reads it.
#[derive(Deserialize)]
#[serde(untagged)]
enum AnyOutput {
    Table(TableOutput),
    Scenario(ScenarioOutput),
}

pub fn run(args: Args) -> ExitCode {
    let result = match &args.command {
        Some(SimCommand::Merge { files }) => merge_files(files),
        None => fly(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Input(msg)) => {
            eprintln!("error: {msg}");
            ExitCode::from(EXIT_INVALID_INPUT)
        }
        Err(Failure::Run(msg)) => {
            eprintln!("error: {msg}");
            ExitCode::FAILURE
        }
    }
}

fn fly(args: &Args) -> Result<(), Failure> {
    if !(args.detect_hz.is_finite() && args.detect_hz > 0.0 && args.detect_hz <= 1000.0) {
        return Err(Failure::Input(format!(
            "--detect-hz: {} is outside (0, 1000]",
            args.detect_hz
        )));
    }
    let config = Config::load(&args.config).map_err(|e| Failure::Input(e.to_string()))?;
    let mut setup = Setup::from_config(&config);
    setup.detection_rate_hz = args.detect_hz;
    let batch = Batch {
        workers: args
            .jobs
            .map_or_else(default_workers, |j| usize::try_from(j).unwrap_or(1)),
        shard: args.shard.unwrap_or(Shard::ALL),
    };
    if let (Some(dir), Some(sensor)) = (&args.calibration_views, args.sensor) {
        return calibration_views(
            &config,
            args.conditions.unwrap_or_default(),
            sensor.into(),
            args.zoom,
            dir,
        );
    }
    match (args.table, args.vehicle) {
        (true, SimVehicle::Sim) => return table_runs(args, &setup, batch),
        (true, SimVehicle::Mavlink) => return mavlink_table(args, &config),
        (false, _) => {}
    }
    match (&args.scenario, args.vehicle) {
        (Some(path), SimVehicle::Sim) if args.sweep.is_some() => {
            sweep_runs(args, path, &setup, batch)
        }
        (Some(path), SimVehicle::Sim) => scenario_runs(args, path, &setup, batch),
        (Some(path), SimVehicle::Mavlink) => mavlink_runs(args, path, &config),
        (None, _) => Err(Failure::Input("give a scenario file or --table".into())),
    }
}

/// `--vehicle mavlink`: each run through the MAVLink path in real time (scaled), scored as the
/// lock-step runs are; the same JSON. The frame-to-command latency goes to stderr.
fn mavlink_runs(args: &Args, path: &Path, config: &Config) -> Result<(), Failure> {
    check_mavlink_args(args)?;
    let scenario = load(path, args.conditions)?;
    let first = args.seed.unwrap_or(scenario.seed);
    let mut runs = Vec::new();
    let mut latencies = Vec::new();
    let total = usize::try_from(args.runs).unwrap_or(usize::MAX);
    for k in args.shard.unwrap_or(Shard::ALL).jobs(total) {
        let run = mavlink_run(
            args,
            config,
            &scenario.with_seed(first.wrapping_add(k as u64)),
            &mut latencies,
        )?;
        if !args.json {
            println!("{}", run_line(&run));
        }
        runs.push(run);
    }
    print_latency(latencies);
    let out = ScenarioOutput {
        scenario: scenario.name.clone(),
        conditions: scenario.conditions,
        first_seed: first,
        runs_total: args.runs,
        shard: args.shard,
        summary: summarize(&runs),
        runs,
    };
    if args.json {
        print_json(&out)
    } else {
        println!("{}", summary_line(&out));
        Ok(())
    }
}

/// `--time-scale` in range. (`--shard` selects the landings a MAVLink batch flies, one after
/// another: a table split over machines, or one landing of it flown again.)
fn check_mavlink_args(args: &Args) -> Result<(), Failure> {
    if !(args.time_scale > 0.0 && args.time_scale <= 8.0) {
        return Err(Failure::Input(format!(
            "--time-scale: {} is outside (0, 8]",
            args.time_scale
        )));
    }
    Ok(())
}

/// One flight of `scenario` (at its seed) through the MAVLink path, its log written with
/// `--log`, its frame-to-command latencies added to `latencies`.
fn mavlink_run(
    args: &Args,
    config: &Config,
    scenario: &Scenario,
    latencies: &mut Vec<std::time::Duration>,
) -> Result<RunResult, Failure> {
    let mut log = match &args.log {
        Some(dir) => Some(alight_trials::RunLog::create(
            dir,
            &scenario.name,
            scenario.seed,
        )?),
        None => None,
    };
    // The first write that fails ends the flight; its error is the run's.
    let mut log_error = None;
    let observe = |flown: Flown<'_>| {
        let Some(log) = log.as_mut() else {
            return ControlFlow::Continue(());
        };
        let written = match flown {
            Flown::Started(header) => log.header(header),
            Flown::Ticked { record, truth } => log.write(record, truth),
        };
        match written {
            Ok(()) => ControlFlow::Continue(()),
            Err(e) => {
                log_error = Some(e);
                ControlFlow::Break(())
            }
        }
    };
    let flight = alight_onboard::mavlink_sim::fly(config, scenario, args.time_scale, observe)
        .map_err(|e| Failure::Run(e.to_string()))?;
    if let Some(e) = log_error {
        return Err(e.into());
    }
    if let Some(log) = log {
        log.finish()?;
    }
    latencies.extend(flight.frame_to_command.iter().copied());
    let td = flight.touchdown;
    // The flight ends at the tick of a touchdown outside Commit, or at Landed: its last
    // mode is the one the lock-step runs judge the touchdown by.
    let outcome = match (flight.mode, td) {
        (mode, Some(td)) if alight_trials::run::crashed(&td, mode) => {
            alight_trials::Outcome::Crashed
        }
        (Mode::Landed, _) => alight_trials::Outcome::Landed,
        (Mode::Aborted, _) => alight_trials::Outcome::Aborted,
        _ => alight_trials::Outcome::Timeout,
    };
    Ok(RunResult {
        seed: scenario.seed,
        outcome,
        on_pad: td.is_some_and(|t| t.on_pad),
        error_m: td.map(|t| t.error_m),
        sim_s: flight.sim_s,
        wall_s: flight.wall_s,
        modes: flight.modes,
        closing_speed_mps: td.map(|t| t.closing_speed_mps),
        hard: td.is_some_and(|t| t.hard),
    })
}

/// The frame-to-command latency through MAVLink, to stderr.
fn print_latency(mut latencies: Vec<std::time::Duration>) {
    latencies.sort();
    let at = |q: f64| latencies.get(((latencies.len() as f64 - 1.0) * q).round() as usize);
    if let (Some(p50), Some(p99)) = (at(0.5), at(0.99)) {
        eprintln!(
            "frame to command through MAVLink: p50 {:.1} ms, p99 {:.1} ms over {} detections",
            p50.as_secs_f64() * 1e3,
            p99.as_secs_f64() * 1e3,
            latencies.len()
        );
    }
}

/// `--calibration-views`: the world's lens for `sensor` under `conditions`, rendered onto a
/// chessboard target from the views `alight_sim::target` chooses, written as `view00.png`, ...
fn calibration_views(
    config: &Config,
    conditions: Conditions,
    sensor: alight_core::Sensor,
    zoom: Option<f64>,
    dir: &Path,
) -> Result<(), Failure> {
    let truth = alight_sim::optics::RawTruth::default()
        .validate_in(&config.root.join("(no scenario)"), conditions)
        .and_then(|t| t.resolve(&config.camera))
        .map_err(|e| Failure::Input(e.to_string()))?;
    let lens = truth.sensor(sensor);
    let (lo, hi) = config.camera.sensor(sensor).zoom_range();
    let zoom = match zoom {
        None => lo,
        Some(z) if hi > lo && (lo..=hi).contains(&z) => z,
        Some(z) => {
            return Err(Failure::Input(format!(
                "--zoom {z}: the {sensor} sensor's factors are {lo} to {hi}"
            )))
        }
    };
    let target = alight_sim::target::TargetDrawing::chessboard(9, 6, 1.2)
        .map_err(|e| Failure::Run(e.to_string()))?;
    let views = alight_sim::target::target_views(lens, zoom, &target)
        .map_err(|e| Failure::Run(e.to_string()))?;
    if super::calibrate::is_video(dir) {
        // A recording of the views, each held still for a second, as a user films the target.
        alight_sim::clip::write_clip(dir, &views, alight_sim::clip::ClipSpec::default())
            .map_err(|e| Failure::Run(e.to_string()))?;
    } else {
        std::fs::create_dir_all(dir)
            .map_err(|e| Failure::Input(format!("{}: {e}", dir.display())))?;
        for (i, view) in views.iter().enumerate() {
            let path = dir.join(format!("view{i:02}.png"));
            alight_vision::image::write_png(&path, view)
                .map_err(|e| Failure::Run(e.to_string()))?;
        }
    }
    eprintln!(
        "{} views of a 9x6 chessboard (square {:.3} m) through the {conditions} {sensor} lens \
         at zoom {zoom} in {}: alight calibrate --chessboard 9x6 --square-m {:.3} {}",
        views.len(),
        target.cell_m(),
        dir.display(),
        target.cell_m(),
        dir.display()
    );
    Ok(())
}

enum Failure {
    /// The configuration, a scenario or a merge input is wrong (exit 2).
    Input(String),
    /// A run could not be carried out (exit 1).
    Run(String),
}

impl From<TrialError> for Failure {
    fn from(e: TrialError) -> Self {
        match e {
            TrialError::UnknownPad { .. } | TrialError::Sim(alight_sim::SimError::Scenario(_)) => {
                Failure::Input(e.to_string())
            }
            other => Failure::Run(other.to_string()),
        }
    }
}

fn load(path: &Path, conditions: Option<Conditions>) -> Result<Scenario, Failure> {
    Scenario::load_in(path, conditions).map_err(|e| Failure::Input(e.to_string()))
}

fn print_json(value: &impl Serialize) -> Result<(), Failure> {
    let text = serde_json::to_string(value).map_err(|e| Failure::Run(e.to_string()))?;
    println!("{text}");
    Ok(())
}

fn scenario_runs(args: &Args, path: &Path, setup: &Setup, batch: Batch) -> Result<(), Failure> {
    let scenario = load(path, args.conditions)?;
    let out = fly_scenario(args, &scenario, setup, batch)?;
    if args.json {
        print_json(&out)
    } else {
        println!("{}", summary_line(&out));
        Ok(())
    }
}

/// `--json` of `--sweep`: the scenario flown at each pad speed.
#[derive(Debug, Serialize, Deserialize, PartialEq)]
pub struct SweepOutput {
    pub scenario: String,
    pub speeds: Vec<SweepRow>,
}

#[derive(Debug, Serialize, Deserialize, PartialEq)]
pub struct SweepRow {
    /// The pad's cruising speed, m/s.
    pub speed_mps: f64,
    pub output: ScenarioOutput,
}

/// `--sweep`: the scenario's pad trajectory at each speed (the same course, turn, cycle or
/// waves), the same seeds at every speed.
fn sweep_runs(args: &Args, path: &Path, setup: &Setup, batch: Batch) -> Result<(), Failure> {
    let scenario = load(path, args.conditions)?;
    let Some(motion) = scenario.pad.motion else {
        return Err(Failure::Input(format!(
            "{}: --sweep varies the pad's speed, and this scenario's pad lies still (add a [pad.motion] table)",
            path.display()
        )));
    };
    let speeds = args.sweep.clone().unwrap_or_default();
    if let Some(bad) = speeds
        .iter()
        .find(|v| !(v.is_finite() && (0.0..=15.0).contains(*v)))
    {
        return Err(Failure::Input(format!(
            "--sweep: {bad} m/s is outside [0, 15]"
        )));
    }
    let mut rows = Vec::with_capacity(speeds.len());
    for speed in speeds {
        let mut at = scenario.clone();
        at.pad.motion = Some(motion.with_speed(speed));
        at.name = format!("{}@{speed}mps", scenario.name);
        let output = fly_scenario(args, &at, setup, batch)?;
        if !args.json {
            println!("{}", summary_line(&output));
        }
        rows.push(SweepRow {
            speed_mps: speed,
            output,
        });
    }
    let out = SweepOutput {
        scenario: scenario.name,
        speeds: rows,
    };
    if args.json {
        return print_json(&out);
    }
    println!("pad speed  success  mean error  std    hard  max closing");
    for r in &out.speeds {
        let s = &r.output.summary;
        let m = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.3}"));
        println!(
            "{:>5.1} m/s  {:>5.0} %  {:>8} m  {:>5}  {:>4}  {:>6} m/s",
            r.speed_mps,
            s.success_rate * 100.0,
            m(s.mean_error_m),
            m(s.std_error_m),
            s.hard_touchdowns,
            s.max_closing_speed_mps
                .map_or("-".to_string(), |v| format!("{v:.2}")),
        );
    }
    Ok(())
}

/// Fly `scenario` --runs times (the run lines printed unless --json).
fn fly_scenario(
    args: &Args,
    scenario: &Scenario,
    setup: &Setup,
    batch: Batch,
) -> Result<ScenarioOutput, Failure> {
    let first = args.seed.unwrap_or(scenario.seed);
    let total = usize::try_from(args.runs).unwrap_or(usize::MAX);
    let jobs = batch.shard.jobs(total);
    let json = args.json;
    let runs = run_jobs(
        &jobs,
        batch.workers,
        |k| {
            run_scenario(
                scenario,
                setup,
                first.wrapping_add(k as u64),
                args.log.as_deref(),
            )
        },
        |_, r| {
            if !json {
                println!("{}", run_line(r));
            }
        },
    )?;
    let runs: Vec<RunResult> = runs.into_iter().map(|(_, r)| r).collect();
    let out = ScenarioOutput {
        scenario: scenario.name.clone(),
        conditions: scenario.conditions,
        first_seed: first,
        runs_total: args.runs,
        shard: args.shard,
        summary: summarize(&runs),
        runs,
    };
    Ok(out)
}

fn summary_line(out: &ScenarioOutput) -> String {
    let f = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.3} m"));
    let s = &out.summary;
    format!(
        "{} ({}): n {}  success {:.0} %  mean error {}  std {}  real-time factor {:.2} per landing",
        out.scenario,
        out.conditions,
        s.n,
        s.success_rate * 100.0,
        f(s.mean_error_m),
        f(s.std_error_m),
        s.real_time_factor
    )
}

fn run_line(r: &RunResult) -> String {
    let modes: Vec<String> = r.modes.iter().map(|(t, m)| format!("{t:.1} {m}")).collect();
    format!(
        "seed {}: {:?} on_pad={} error={} sim {:.1} s wall {:.1} s\n  modes: {}",
        r.seed,
        r.outcome,
        r.on_pad,
        r.error_m.map_or("-".to_string(), |e| format!("{e:.3} m")),
        r.sim_s,
        r.wall_s,
        modes.join(", ")
    )
}

/// The table's three presets under `--conditions`.
fn table_bases(args: &Args) -> Result<TableBases, Failure> {
    let [visual, active_ir, passive_ir] = TABLE_PRESETS.map(|f| args.scenarios.join(f));
    let conditions = Some(args.conditions.unwrap_or_default());
    Ok(TableBases {
        visual: load(&visual, conditions)?,
        active_ir: load(&active_ir, conditions)?,
        passive_ir: load(&passive_ir, conditions)?,
    })
}

fn table_runs(args: &Args, setup: &Setup, batch: Batch) -> Result<(), Failure> {
    let bases = table_bases(args)?;
    let seed = args.seed.unwrap_or(1);
    let json = args.json;
    let landings_total = alight_trials::table::table_scenarios(&bases, seed, args.runs).len();
    let (table, runs) = run_table(
        &bases,
        setup,
        seed,
        args.runs,
        batch,
        args.log.as_deref(),
        |run| {
            if !json {
                println!("{}", table_line(run));
            }
        },
    )?;
    print_table(
        &TableOutput {
            conditions: bases.visual.conditions,
            seed,
            repeats: args.runs,
            landings_total,
            shard: args.shard,
            runs,
            table,
        },
        json,
    )
}

fn print_table(out: &TableOutput, json: bool) -> Result<(), Failure> {
    if json {
        print_json(out)
    } else {
        println!("conditions: {}", out.conditions);
        print!("{}", render_text(&out.table));
        Ok(())
    }
}

/// The line printed after each of the table's landings.
fn table_line(run: &TableRun) -> String {
    format!(
        "{} from {:.0} m up, {:.0} m away: {}",
        run.kind.as_str(),
        run.altitude_m,
        run.distance_m,
        run_line(&run.result)
    )
}

/// `--table --vehicle mavlink`: the table's landings one after another through the MAVLink
/// path (on the wall clock, scaled), scored and printed as the lock-step table is.
fn mavlink_table(args: &Args, config: &Config) -> Result<(), Failure> {
    check_mavlink_args(args)?;
    let bases = table_bases(args)?;
    let seed = args.seed.unwrap_or(1);
    let scenarios = alight_trials::table::table_scenarios(&bases, seed, args.runs);
    let jobs = args.shard.unwrap_or(Shard::ALL).jobs(scenarios.len());
    let mut runs = Vec::with_capacity(jobs.len());
    let mut latencies = Vec::new();
    for index in jobs {
        let (kind, s) = &scenarios[index];
        let run = TableRun {
            index,
            kind: *kind,
            altitude_m: s.start.altitude_m,
            distance_m: s.start.distance_m,
            result: mavlink_run(args, config, s, &mut latencies)?,
        };
        if !args.json {
            println!("{}", table_line(&run));
        }
        runs.push(run);
    }
    print_latency(latencies);
    print_table(
        &TableOutput {
            conditions: bases.visual.conditions,
            seed,
            repeats: args.runs,
            landings_total: scenarios.len(),
            shard: args.shard,
            table: table(&runs),
            runs,
        },
        args.json,
    )
}

fn merge_files(files: &[PathBuf]) -> Result<(), Failure> {
    let mut parts = Vec::with_capacity(files.len());
    for f in files {
        let text = std::fs::read_to_string(f)
            .map_err(|e| Failure::Input(format!("{}: {e}", f.display())))?;
        let part: AnyOutput = serde_json::from_str(text.trim()).map_err(|e| {
            Failure::Input(format!(
                "{}: not the --json output of `alight sim` or `alight sim --table` ({e})",
                f.display()
            ))
        })?;
        parts.push((f.clone(), part));
    }
    match merge(parts).map_err(Failure::Input)? {
        AnyOutput::Table(t) => print_json(&t),
        AnyOutput::Scenario(s) => print_json(&s),
    }
}

/// Join shards of one batch: every landing exactly once, the summary recomputed.
fn merge(parts: Vec<(PathBuf, AnyOutput)>) -> Result<AnyOutput, String> {
    let name = |p: &Path| p.display().to_string();
    let mut tables = Vec::new();
    let mut scenarios = Vec::new();
    for (path, part) in parts {
        match part {
            AnyOutput::Table(t) => tables.push((path, t)),
            AnyOutput::Scenario(s) => scenarios.push((path, s)),
        }
    }
    if !tables.is_empty() && !scenarios.is_empty() {
        return Err(format!(
            "{} is a table's output but {} a scenario's: merge the shards of one batch",
            name(&tables[0].0),
            name(&scenarios[0].0)
        ));
    }
    if let Some((first_path, first)) = tables.first() {
        let key = (
            first.conditions,
            first.seed,
            first.repeats,
            first.landings_total,
        );
        let mut slots: Vec<Option<TableRun>> = vec![None; first.landings_total];
        for (path, t) in &tables {
            if (t.conditions, t.seed, t.repeats, t.landings_total) != key {
                return Err(format!(
                    "{} is from another batch than {} (conditions, seed, repeats or size differ)",
                    name(path),
                    name(first_path)
                ));
            }
            for run in &t.runs {
                let slot = slots.get_mut(run.index).ok_or_else(|| {
                    format!("{}: landing {} is outside the batch", name(path), run.index)
                })?;
                if slot.replace(run.clone()).is_some() {
                    return Err(format!(
                        "{}: landing {} is in more than one shard",
                        name(path),
                        run.index
                    ));
                }
            }
        }
        let runs = complete(slots)?;
        return Ok(AnyOutput::Table(TableOutput {
            conditions: first.conditions,
            seed: first.seed,
            repeats: first.repeats,
            landings_total: first.landings_total,
            shard: None,
            table: table(&runs),
            runs,
        }));
    }
    let (first_path, first) = scenarios.first().ok_or("no files to merge")?;
    let total = usize::try_from(first.runs_total).map_err(|e| e.to_string())?;
    let key = (&first.scenario, first.conditions, first.first_seed, total);
    let mut slots: Vec<Option<RunResult>> = vec![None; total];
    for (path, s) in &scenarios {
        if (
            &s.scenario,
            s.conditions,
            s.first_seed,
            s.runs_total as usize,
        ) != key
        {
            return Err(format!(
                "{} is from another batch than {} (scenario, conditions, seed or size differ)",
                name(path),
                name(first_path)
            ));
        }
        for run in &s.runs {
            let k = run.seed.wrapping_sub(first.first_seed) as usize;
            let slot = slots
                .get_mut(k)
                .ok_or_else(|| format!("{}: seed {} is outside the batch", name(path), run.seed))?;
            if slot.replace(run.clone()).is_some() {
                return Err(format!(
                    "{}: seed {} is in more than one shard",
                    name(path),
                    run.seed
                ));
            }
        }
    }
    let runs = complete(slots)?;
    Ok(AnyOutput::Scenario(ScenarioOutput {
        scenario: first.scenario.clone(),
        conditions: first.conditions,
        first_seed: first.first_seed,
        runs_total: first.runs_total,
        shard: None,
        summary: summarize(&runs),
        runs,
    }))
}

/// The landings in order, or which are missing.
fn complete<T>(slots: Vec<Option<T>>) -> Result<Vec<T>, String> {
    let missing: Vec<usize> = (0..slots.len()).filter(|i| slots[*i].is_none()).collect();
    if !missing.is_empty() {
        let shown: Vec<String> = missing.iter().take(10).map(|i| i.to_string()).collect();
        return Err(format!(
            "{} of {} landings are in no file (first: {}): a shard is missing",
            missing.len(),
            slots.len(),
            shown.join(", ")
        ));
    }
    Ok(slots.into_iter().flatten().collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(scenario: PathBuf, config: PathBuf) -> Args {
        Args {
            command: None,
            scenario: Some(scenario),
            table: false,
            runs: 1,
            seed: None,
            json: true,
            log: None,
            config,
            detect_hz: 7.0,
            scenarios: PathBuf::from("config/scenarios"),
            conditions: None,
            jobs: Some(1),
            shard: None,
            calibration_views: None,
            sensor: None,
            zoom: None,
            vehicle: SimVehicle::Sim,
            time_scale: 2.0,
            sweep: None,
        }
    }

    fn repo(p: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(p)
    }

    #[test]
    fn a_bad_scenario_or_config_exits_with_2() {
        let dir = tempfile::tempdir().expect("temp dir");
        let bad = dir.path().join("bad.toml");
        std::fs::write(&bad, "name = \"x\"\ntime_limit_s = -1\n").expect("write");
        let config = repo("config/alight.toml");
        assert_eq!(
            run(args(bad, config.clone())),
            ExitCode::from(EXIT_INVALID_INPUT)
        );
        let missing = dir.path().join("missing.toml");
        assert_eq!(
            run(args(missing.clone(), config)),
            ExitCode::from(EXIT_INVALID_INPUT)
        );
        assert_eq!(
            run(args(repo("config/scenarios/active-ir-15m.toml"), missing)),
            ExitCode::from(EXIT_INVALID_INPUT)
        );
    }

    #[test]
    fn a_sweep_needs_a_moving_pad_and_speeds_in_range() {
        let config = repo("config/alight.toml");
        let sweep = |scenario: &str, speeds: Vec<f64>| {
            let mut a = args(repo(scenario), config.clone());
            a.sweep = Some(speeds);
            match fly(&a) {
                Err(Failure::Input(msg)) => msg,
                other => panic!("{scenario}: {:?}", other.is_ok()),
            }
        };
        let still = sweep("config/scenarios/active-ir-15m.toml", vec![1.0]);
        assert!(still.contains("[pad.motion]"), "{still}");
        let fast = sweep(
            "config/scenarios/moving-boat-realistic.toml",
            vec![1.0, 20.0],
        );
        assert!(fast.contains("--sweep: 20"), "{fast}");
    }

    fn result(seed: u64) -> RunResult {
        RunResult {
            seed,
            outcome: alight_trials::Outcome::Landed,
            on_pad: true,
            error_m: Some(0.01 * seed as f64),
            sim_s: 10.0,
            wall_s: 1.0,
            modes: Vec::new(),
            closing_speed_mps: Some(0.6),
            hard: false,
        }
    }

    fn part(shard: Shard, seeds: &[u64]) -> AnyOutput {
        let runs: Vec<RunResult> = seeds.iter().map(|s| result(*s)).collect();
        AnyOutput::Scenario(ScenarioOutput {
            scenario: "s".into(),
            conditions: Conditions::Realistic,
            first_seed: 10,
            runs_total: 4,
            shard: Some(shard),
            summary: summarize(&runs),
            runs,
        })
    }

    #[test]
    fn merge_refuses_missing_duplicate_and_foreign_shards() {
        let p = |s: &str| PathBuf::from(s);
        let s1 = Shard { index: 1, count: 2 };
        let s2 = Shard { index: 2, count: 2 };
        let ok = merge(vec![
            (p("a"), part(s1, &[10, 12])),
            (p("b"), part(s2, &[11, 13])),
        ]);
        match ok {
            Ok(AnyOutput::Scenario(s)) => {
                let seeds: Vec<u64> = s.runs.iter().map(|r| r.seed).collect();
                assert_eq!(seeds, [10, 11, 12, 13]);
                assert_eq!(s.summary, summarize(&s.runs));
                assert_eq!(s.shard, None);
            }
            _ => panic!("merge failed"),
        }
        let missing = merge(vec![(p("a"), part(s1, &[10, 12]))])
            .err()
            .unwrap_or_default();
        assert!(
            missing.contains("2 of 4 landings are in no file"),
            "{missing}"
        );
        let twice = merge(vec![
            (p("a"), part(s1, &[10, 12])),
            (p("b"), part(s1, &[10, 12])),
        ])
        .err()
        .unwrap_or_default();
        assert!(
            twice.contains("b: seed 10 is in more than one shard"),
            "{twice}"
        );
        let mut other = part(s2, &[11, 13]);
        if let AnyOutput::Scenario(s) = &mut other {
            s.conditions = Conditions::Ideal;
        }
        let foreign = merge(vec![(p("a"), part(s1, &[10, 12])), (p("b"), other)])
            .err()
            .unwrap_or_default();
        assert!(
            foreign.contains("b is from another batch than a"),
            "{foreign}"
        );
    }
}
