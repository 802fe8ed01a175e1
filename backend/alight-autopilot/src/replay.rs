//! Flight replay: a recorded flight's policy inputs fed through a policy again, tick by tick,
//! and where its commands and modes differ from the recorded ones.
//!
//! A flight log (`alight serve`'s recorder, `alight sim --log`) is JSON lines: first a
//! [`FlightHeader`] (the format's version, the camera, the policy's parameters and the pads the
//! ticks can name), then one tick record per line, each carrying its [`PolicyStep`]: what the
//! policy was given and what it decided. The policy is a pure function of its parameters, the
//! camera, the pad and the observations from its arming tick on (`Policy::step`), so a fresh
//! policy with the recorded parameters reproduces every recorded command exactly, and a changed
//! policy (`alight replay LOG --policy FILE`) shows where it would have decided otherwise. The
//! observations stay the recorded ones: a replay is open loop; after the first difference the
//! flight the new policy would have flown is not known, only what it would have commanded in
//! the recorded situations.

use crate::control::LoopConfig;
use crate::record::PolicyStep;
use alight_core::{CameraRig, Command, Mode, PadLayout, Policy, PolicyParams};
use serde::{Deserialize, Serialize};

/// The flight log format [`FlightHeader::version`] names. Version 1: a header line, then tick
/// records with `policy` ([`PolicyStep`]).
pub const FLIGHT_LOG_VERSION: u32 = 1;

/// The first line of a flight log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlightHeader {
    /// [`FLIGHT_LOG_VERSION`] when written.
    pub version: u32,
    pub camera: CameraRig,
    pub policy: PolicyParams,
    /// Every pad a tick's `pad` can name (the service's whole list: the operator can select
    /// another during the flight).
    pub pads: Vec<PadLayout>,
}

impl FlightHeader {
    /// The header of a flight flown by a loop with `cfg`, among `pads` (the loop's own pad is
    /// added when missing).
    pub fn new(cfg: &LoopConfig, pads: impl IntoIterator<Item = PadLayout>) -> FlightHeader {
        let mut pads: Vec<PadLayout> = pads.into_iter().collect();
        if !pads.iter().any(|p| p.id == cfg.pad.id) {
            pads.push(cfg.pad.clone());
        }
        FlightHeader {
            version: FLIGHT_LOG_VERSION,
            camera: cfg.camera.clone(),
            policy: cfg.policy,
            pads,
        }
    }
}

/// The part of a tick record that replay reads.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct ReplayTick {
    /// The selected pad's id.
    pub pad: String,
    pub policy: PolicyStep,
}

/// A tick whose replayed command differs from the recorded one.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Difference {
    /// The tick's index in the flight, from 0.
    pub tick: usize,
    /// The loop's clock, seconds.
    pub time_s: f64,
    /// The command's fields that differ (`mode`, `velocity`, `gimbal`, `zoom`, `stream`,
    /// `land`, `authority`).
    pub fields: Vec<&'static str>,
    pub recorded: Command,
    pub replayed: Command,
}

/// A mode and when it was entered, seconds on the loop's clock.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ModeSpan {
    pub time_s: f64,
    pub mode: Mode,
}

/// What a replay found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplayReport {
    pub ticks: usize,
    pub differing_ticks: usize,
    /// `None` when every replayed command equals the recorded one.
    pub first_difference: Option<Difference>,
    /// The recorded flight's modes, each when entered.
    pub recorded_modes: Vec<ModeSpan>,
    /// The replayed policy's modes over the same ticks.
    pub replayed_modes: Vec<ModeSpan>,
    /// Each tick's recorded and replayed command (for `--plot`; not serialized).
    #[serde(skip)]
    pub commands: Vec<(f64, Command, Command)>,
}

/// Why a log cannot be replayed.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ReplayError {
    #[error("line {line}: {reason}")]
    Line { line: usize, reason: String },
    #[error("the log has no header line (a flight log starts with one, since version 1)")]
    NoHeader,
    #[error("flight log version {found}; this alight reads version {FLIGHT_LOG_VERSION}")]
    Version { found: u32 },
    #[error("tick {tick}: pad `{pad}` is not among the header's pads")]
    UnknownPad { tick: usize, pad: String },
    #[error("the log has no ticks")]
    NoTicks,
}

/// A flight log's header and ticks. Blank lines are skipped; errors name the 1-based line.
pub fn read_log(text: &str) -> Result<(FlightHeader, Vec<ReplayTick>), ReplayError> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (i, first) = lines.next().ok_or(ReplayError::NoTicks)?;
    let first: serde_json::Value = serde_json::from_str(first).map_err(|e| ReplayError::Line {
        line: i + 1,
        reason: format!("not JSON: {e}"),
    })?;
    let Some(version) = first.get("version") else {
        return Err(ReplayError::NoHeader);
    };
    let found = version.as_u64().unwrap_or(0);
    if found != u64::from(FLIGHT_LOG_VERSION) {
        return Err(ReplayError::Version {
            found: u32::try_from(found).unwrap_or(u32::MAX),
        });
    }
    let header: FlightHeader = serde_json::from_value(first).map_err(|e| ReplayError::Line {
        line: i + 1,
        reason: format!("not a flight log header: {e}"),
    })?;
    let ticks = lines
        .map(|(i, l)| {
            serde_json::from_str(l).map_err(|e| ReplayError::Line {
                line: i + 1,
                reason: format!("not a tick record: {e}"),
            })
        })
        .collect::<Result<Vec<ReplayTick>, _>>()?;
    if ticks.is_empty() {
        return Err(ReplayError::NoTicks);
    }
    Ok((header, ticks))
}

/// Feed `ticks` through a policy with `params` (the header's, or a changed one) for the
/// header's camera and pads, and compare each command with the recorded one. A fresh policy is
/// built at the first tick and wherever the loop built one ([`PolicyStep::restarted`]).
pub fn replay(
    header: &FlightHeader,
    params: PolicyParams,
    ticks: &[ReplayTick],
) -> Result<ReplayReport, ReplayError> {
    let mut policy: Option<Policy> = None;
    let mut report = ReplayReport {
        ticks: ticks.len(),
        differing_ticks: 0,
        first_difference: None,
        recorded_modes: Vec::new(),
        replayed_modes: Vec::new(),
        commands: Vec::with_capacity(ticks.len()),
    };
    for (k, t) in ticks.iter().enumerate() {
        let step = &t.policy;
        let p = match policy.as_mut() {
            Some(p) if !step.restarted => p,
            _ => {
                let pad = header.pads.iter().find(|p| p.id == t.pad).ok_or_else(|| {
                    ReplayError::UnknownPad {
                        tick: k,
                        pad: t.pad.clone(),
                    }
                })?;
                policy.insert(Policy::for_pad(params, &header.camera, pad))
            }
        };
        let replayed = p.step(&step.observation, step.now);
        let time_s = step.now.as_secs_f64();
        note_mode(&mut report.recorded_modes, time_s, step.command.mode);
        note_mode(&mut report.replayed_modes, time_s, replayed.mode);
        let fields = differing_fields(&step.command, &replayed);
        if !fields.is_empty() {
            report.differing_ticks += 1;
            if report.first_difference.is_none() {
                report.first_difference = Some(Difference {
                    tick: k,
                    time_s,
                    fields,
                    recorded: step.command.clone(),
                    replayed: replayed.clone(),
                });
            }
        }
        report
            .commands
            .push((time_s, step.command.clone(), replayed));
    }
    Ok(report)
}

fn note_mode(modes: &mut Vec<ModeSpan>, time_s: f64, mode: Mode) {
    if modes.last().map(|m| m.mode) != Some(mode) {
        modes.push(ModeSpan { time_s, mode });
    }
}

fn differing_fields(a: &Command, b: &Command) -> Vec<&'static str> {
    [
        ("mode", a.mode != b.mode),
        ("velocity", a.velocity != b.velocity),
        ("gimbal", a.gimbal != b.gimbal),
        ("zoom", a.zoom != b.zoom),
        ("stream", a.stream != b.stream),
        ("land", a.land != b.land),
        ("authority", a.authority != b.authority),
    ]
    .into_iter()
    .filter_map(|(name, differs)| differs.then_some(name))
    .collect()
}

impl std::fmt::Display for ReplayReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let path = |modes: &[ModeSpan]| {
            modes
                .iter()
                .map(|m| format!("{} ({:.1} s)", m.mode, m.time_s))
                .collect::<Vec<_>>()
                .join(" -> ")
        };
        writeln!(
            f,
            "{} ticks, {} differ ({:.1} %)",
            self.ticks,
            self.differing_ticks,
            100.0 * self.differing_ticks as f64 / self.ticks.max(1) as f64
        )?;
        match &self.first_difference {
            None => writeln!(f, "every replayed command equals the recorded one")?,
            Some(d) => {
                writeln!(
                    f,
                    "first difference at tick {} ({:.2} s): {}",
                    d.tick,
                    d.time_s,
                    d.fields.join(", ")
                )?;
                writeln!(f, "  recorded: {}", describe(&d.recorded))?;
                writeln!(f, "  replayed: {}", describe(&d.replayed))?;
            }
        }
        writeln!(f, "recorded modes: {}", path(&self.recorded_modes))?;
        write!(f, "replayed modes: {}", path(&self.replayed_modes))
    }
}

fn describe(c: &Command) -> String {
    let v = c.velocity;
    format!(
        "{} forward {:.3} right {:.3} up {:.3} m/s yaw {:.2} deg/s, gimbal {:?}, zoom {:?}{}{}",
        c.mode,
        v.forward_mps,
        v.right_mps,
        v.up_mps,
        v.yaw_rate_dps,
        c.gimbal,
        c.zoom,
        c.stream
            .map(|s| format!(", stream {s:?}"))
            .unwrap_or_default(),
        if c.land { ", land" } else { "" }
    )
}
