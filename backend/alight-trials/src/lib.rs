//! alight's headless scenario runner: whole landings in the simulator, lock-step, through the
//! real renderer, detector, policy and control loop (nothing is computed from ground truth in
//! the loop; the truth only scores and logs).
//!
//! # Layout
//! - [`run`]: [`run_scenario`]: one landing ([`Setup`] from the configuration, per-tick JSON
//!   lines with `--log`).
//! - [`summary`]: [`RunResult`], [`Outcome`], [`Summary`] in the JSON shapes `alight sim` prints.
//! - [`table`]: the paper's experiment design (SPEC §7): [`run_table`] and the table beside
//!   the paper's.
//! - [`parallel`]: many landings across cores ([`run_jobs`]) and machines ([`Shard`]).

pub mod parallel;
pub mod run;
pub mod summary;
pub mod table;

pub use parallel::{run_jobs, Shard};
pub use run::{run_scenario, run_watched, run_with, RunLog, Setup, Tick, TrialError, Watch};
pub use summary::{summarize, Outcome, RunResult, Summary};
pub use table::{run_table, Batch, PadType, Table, TableRow, TableRun};
