//! The flight recorder: one JSON-lines file per armed flight in the data directory.
//!
//! The loop thread hands each tick to a writer thread over a bounded channel with `try_send`, so
//! a slow disk can never block the loop: when the channel is full the line is dropped and
//! counted (`alight_recorder_dropped_total`). A flight starts at the tick that armed and ends
//! with the first tick that is no longer armed (Landed, Aborted), both included.
//!
//! The logs keep within a disk budget ([`RecorderConfig`]): at the start of a flight and every
//! [`CHECK_EVERY_LINES`] lines of it, the oldest logs are deleted until all of them fit the
//! budget and the file system keeps its free-space floor, never the flight being recorded. When
//! no older log is left and the floor is still not met, the current flight's lines are dropped
//! (and counted) until space comes back; the landing goes on.

use crate::event::Event;
use crate::metrics::Metrics;
use crate::settings::RecorderConfig;
use alight_autopilot::{AbortReason, FlightHeader, TickRecord};
use serde::Serialize;
use std::collections::HashMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

/// Lines the writer may fall behind before lines are dropped (about 3 minutes at 20 Hz).
const QUEUE_LINES: usize = 4096;

/// Lines of a flight between two checks of the disk budget (10 s at 20 Hz, about 50 kB).
pub const CHECK_EVERY_LINES: u64 = 200;

/// One line of a flight log: the loop's tick record with `events` replaced by every event of
/// the tick (the operator's requests as the service saw them, then the loop's) and `tick`, the
/// tick's number within the flight from 0. Built into JSON on the writer thread.
#[derive(Debug, Clone)]
pub struct LogLine {
    pub tick: u64,
    pub record: Arc<TickRecord>,
    pub events: Vec<Event>,
}

impl LogLine {
    /// The JSON object written as one line.
    pub fn to_json(&self) -> Result<serde_json::Value, serde_json::Error> {
        let mut line = match serde_json::to_value(self.record.as_ref())? {
            serde_json::Value::Object(m) => m,
            other => {
                let mut m = serde_json::Map::new();
                m.insert("record".into(), other);
                m
            }
        };
        line.insert("tick".into(), self.tick.into());
        line.insert("events".into(), serde_json::to_value(&self.events)?);
        Ok(serde_json::Value::Object(line))
    }
}

enum Message {
    /// A flight begins; `header` is its log's first line.
    Start {
        id: String,
        header: Box<FlightHeader>,
    },
    Line(LogLine),
    Finish,
}

/// A flight log on disk, as `GET /api/flights` lists it.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct FlightSummary {
    pub id: String,
    pub bytes: u64,
    /// Number of ticks in the log (its lines but the header).
    pub ticks: u64,
    /// When the flight was armed, UTC, ISO 8601 (from its id; none for a file named otherwise).
    #[schema(example = "2026-12-24T18:30:05Z")]
    pub started_utc: Option<String>,
    /// From its first tick to its last, seconds (none before a tick is written).
    pub duration_s: Option<f64>,
    /// The selected pad at its last tick.
    pub pad: Option<String>,
    /// How it ended, read from its last tick.
    pub outcome: FlightOutcome,
    /// Why it was aborted, when it was (`operator`, `client_lost`, `shutdown`,
    /// `pilot_override`, `authority_lost`).
    #[schema(value_type = Option<String>, example = "pilot_override")]
    pub abort_reason: Option<AbortReason>,
}

/// How a recorded flight ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum FlightOutcome {
    Landed,
    Aborted,
    /// Its last tick is still armed: the flight being recorded, or one cut short (the service
    /// was killed, or the disk filled).
    Unfinished,
    /// No tick readable yet.
    Empty,
}

/// What a listing needs of a log's last tick.
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
struct LastTick {
    time_s: f64,
    mode: alight_core::Mode,
    pad: Option<String>,
    #[serde(default)]
    abort_reason: Option<AbortReason>,
}

/// The loop thread's handle on the writer.
pub struct Recorder {
    tx: Option<SyncSender<Message>>,
    writer: Option<JoinHandle<()>>,
    dir: PathBuf,
    metrics: Arc<Metrics>,
    current: Option<(String, u64)>,
}

impl Recorder {
    /// Start the writer thread. `dir` is created if needed; when it cannot be, the service runs
    /// on with the fault reported (`Metrics::recorder_fault`) and the writer tries again at
    /// each flight: a landing never waits for its log.
    pub fn start(
        dir: PathBuf,
        budget: RecorderConfig,
        metrics: Arc<Metrics>,
    ) -> std::io::Result<Recorder> {
        let (tx, rx) = sync_channel(QUEUE_LINES);
        let mut writer = Writer {
            dir: dir.clone(),
            budget,
            metrics: metrics.clone(),
            fault: None,
        };
        writer.make_dir();
        let writer = std::thread::Builder::new()
            .name("alight-recorder".into())
            .spawn(move || writer.run(rx))?;
        Ok(Recorder {
            tx: Some(tx),
            writer: Some(writer),
            dir,
            metrics,
            current: None,
        })
    }

    /// The id of the flight being recorded, if any.
    pub fn current_flight(&self) -> Option<&str> {
        self.current.as_ref().map(|(id, _)| id.as_str())
    }

    /// Record one tick: starts a flight when `armed` becomes true (its log's first line is
    /// `header()`'s), ends it (after writing this line) when it becomes false. Never blocks.
    pub fn tick(
        &mut self,
        record: Arc<TickRecord>,
        events: Vec<Event>,
        header: impl FnOnce() -> FlightHeader,
    ) {
        let armed = record.armed;
        if self.current.is_none() {
            if !armed {
                return;
            }
            let id = new_flight_id(&self.dir);
            self.send(Message::Start {
                id: id.clone(),
                header: Box::new(header()),
            });
            self.current = Some((id, 0));
        }
        let Some((_, tick)) = self.current.as_mut() else {
            return;
        };
        let line = LogLine {
            tick: *tick,
            record,
            events,
        };
        *tick += 1;
        self.send(Message::Line(line));
        if !armed {
            self.send(Message::Finish);
            self.current = None;
        }
    }

    fn send(&self, m: Message) {
        let Some(tx) = &self.tx else { return };
        match tx.try_send(m) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => {
                self.metrics
                    .recorder_dropped
                    .fetch_add(1, Ordering::Relaxed);
            }
            Err(TrySendError::Disconnected(_)) => {
                self.metrics
                    .recorder_dropped
                    .fetch_add(1, Ordering::Relaxed);
            }
        }
    }

    /// Finish the current flight, flush and stop the writer.
    pub fn close(mut self) {
        self.shut();
    }

    fn shut(&mut self) {
        if self.current.take().is_some() {
            self.send(Message::Finish);
        }
        self.tx = None;
        if let Some(w) = self.writer.take() {
            if w.join().is_err() {
                tracing::error!("the flight recorder thread panicked");
            }
        }
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        self.shut();
    }
}

/// The writer thread's side: where logs go and the budget they keep.
struct Writer {
    dir: PathBuf,
    budget: RecorderConfig,
    metrics: Arc<Metrics>,
    /// The fault last reported (a copy of `metrics.recorder_fault`, read without the lock).
    fault: Option<String>,
}

/// The flight being written.
struct Current {
    id: String,
    path: PathBuf,
    /// `None` while the file cannot be created (tried again at each budget check).
    file: Option<BufWriter<File>>,
    /// The header, until it is written (before the first tick that is).
    header: Option<Box<FlightHeader>>,
    lines: u64,
    /// The free-space floor allows writing.
    writing: bool,
}

impl Writer {
    fn run(mut self, rx: Receiver<Message>) {
        let mut current: Option<Current> = None;
        for m in rx {
            match m {
                Message::Start { id, header } => {
                    let path = log_file(&self.dir, &id);
                    let mut c = Current {
                        id,
                        path,
                        file: None,
                        header: Some(header),
                        lines: 0,
                        writing: true,
                    };
                    self.check(&mut c);
                    current = Some(c);
                }
                Message::Line(line) => {
                    let Some(c) = current.as_mut() else {
                        continue;
                    };
                    c.lines += 1;
                    if c.lines.is_multiple_of(CHECK_EVERY_LINES) {
                        self.check(c);
                    }
                    let (true, Some(w)) = (c.writing, c.file.as_mut()) else {
                        self.metrics
                            .recorder_dropped
                            .fetch_add(1, Ordering::Relaxed);
                        continue;
                    };
                    // Written from the typed header, so that `version` comes first.
                    let header = c.header.take();
                    let written = header
                        .map_or(Ok(()), |h| write_line(w, &*h))
                        .and_then(|()| write_line(w, &line.to_json()?))
                        .and_then(|()| w.flush());
                    match written {
                        Ok(()) => self.report(None),
                        Err(e) => {
                            self.metrics
                                .recorder_dropped
                                .fetch_add(1, Ordering::Relaxed);
                            self.report(Some(format!(
                                "writing flight log {}: {e}",
                                c.path.display()
                            )));
                        }
                    }
                }
                Message::Finish => {
                    if let Some(Current {
                        path,
                        file: Some(mut w),
                        ..
                    }) = current.take()
                    {
                        if let Err(e) = w.flush().and_then(|()| w.get_ref().sync_all()) {
                            self.report(Some(format!(
                                "syncing flight log {}: {e}",
                                path.display()
                            )));
                        }
                    }
                }
            }
        }
        if let Some(Current {
            file: Some(mut w), ..
        }) = current
        {
            let _ = w.flush();
        }
    }

    /// Create the log directory if needed; `false` (with the fault reported) when it cannot be.
    fn make_dir(&mut self) -> bool {
        match std::fs::create_dir_all(&self.dir) {
            Ok(()) => true,
            Err(e) => {
                self.report(Some(format!(
                    "cannot create the flight log directory {}: {e}",
                    self.dir.display()
                )));
                false
            }
        }
    }

    /// At the start of a flight and every [`CHECK_EVERY_LINES`] lines: keep the budget, and
    /// create the file if it is not there yet.
    fn check(&mut self, c: &mut Current) {
        if !self.make_dir() {
            return;
        }
        c.writing = self.keep_budget(&c.id);
        if !c.writing {
            self.report(Some(format!(
                "the flight log's file system is below the recorder's free-space floor of {} MB \
                 with no older log to delete: the lines of {} are dropped until space comes back",
                self.budget.min_free_bytes / 1_000_000,
                c.id
            )));
            return;
        }
        if c.file.is_some() {
            return;
        }
        // Append: a file created, then lost to a fault, keeps what it had.
        match std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&c.path)
        {
            Ok(f) => {
                c.file = Some(BufWriter::new(f));
                self.report(None);
            }
            Err(e) => self.report(Some(format!(
                "cannot create flight log {}: {e}",
                c.path.display()
            ))),
        }
    }

    /// Report a fault (`Some`), or that logs are written again (`None`): in the log at each
    /// change, in `Metrics::recorder_fault` for `/metrics` and `/api/status`. Without a change
    /// it is one comparison, so it can follow every line.
    fn report(&mut self, fault: Option<String>) {
        if fault == self.fault {
            return;
        }
        match &fault {
            Some(f) => tracing::error!(dir = %self.dir.display(), "{f}; the landing goes on"),
            None => tracing::info!(dir = %self.dir.display(), "flight logs are written again"),
        }
        self.fault.clone_from(&fault);
        *self
            .metrics
            .recorder_fault
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner) = fault;
    }

    /// Delete what the budget asks and say whether the current flight may be written.
    fn keep_budget(&self, current: &str) -> bool {
        let flights = match flight_files(&self.dir).and_then(|files| {
            files
                .into_iter()
                .map(|(id, path)| Ok((id, std::fs::metadata(path)?.len())))
                .collect::<std::io::Result<Vec<_>>>()
        }) {
            Ok(f) => f,
            Err(e) => {
                tracing::warn!(dir = %self.dir.display(), "cannot list flight logs for the recorder's budget: {e}");
                return true;
            }
        };
        let free = match free_bytes(&self.dir) {
            Ok(free) => free,
            Err(e) => {
                tracing::warn!(dir = %self.dir.display(), "cannot read the free space for the recorder's floor: {e}");
                u64::MAX
            }
        };
        let plan = prune(&flights, Some(current), free, self.budget);
        for id in &plan.delete {
            let path = log_file(&self.dir, id);
            match std::fs::remove_file(&path) {
                Ok(()) => {
                    self.metrics
                        .recorder_deleted
                        .fetch_add(1, Ordering::Relaxed);
                    tracing::warn!(path = %path.display(), "deleted the oldest flight log to keep the recorder's disk budget");
                }
                Err(e) => {
                    tracing::error!(path = %path.display(), "cannot delete a flight log over the recorder's budget: {e}");
                }
            }
        }
        self.metrics
            .recorder_below_floor
            .store(u64::from(!plan.write_current), Ordering::Relaxed);
        plan.write_current
    }
}

/// What the disk budget asks of the log directory.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Pruning {
    /// Flight ids to delete, oldest first.
    pub delete: Vec<String>,
    /// Whether the current flight may be written: the free-space floor holds once `delete` is
    /// gone.
    pub write_current: bool,
}

/// The logs to delete so that the logs together fit `budget.max_total_bytes` and the file
/// system keeps `budget.min_free_bytes`: the oldest first, never `current`. `flights` are
/// `(id, bytes)`, oldest first (as [`flight_files`] orders them); `free_bytes` is the file
/// system's space available now.
pub fn prune(
    flights: &[(String, u64)],
    current: Option<&str>,
    free_bytes: u64,
    budget: RecorderConfig,
) -> Pruning {
    let mut total: u64 = flights.iter().map(|(_, b)| b).sum();
    let mut free = free_bytes;
    let mut delete = Vec::new();
    for (id, bytes) in flights {
        if total <= budget.max_total_bytes && free >= budget.min_free_bytes {
            break;
        }
        if current == Some(id.as_str()) {
            continue;
        }
        delete.push(id.clone());
        total -= bytes;
        free = free.saturating_add(*bytes);
    }
    Pruning {
        delete,
        write_current: free >= budget.min_free_bytes,
    }
}

/// Space available to an unprivileged writer on the file system holding `dir`, bytes.
fn free_bytes(dir: &Path) -> std::io::Result<u64> {
    let st = rustix::fs::statvfs(dir)?;
    Ok(st.f_bavail.saturating_mul(st.f_frsize))
}

/// `flight-YYYYMMDDTHHMMSSZ`, with `-N` appended when that name is taken.
fn new_flight_id(dir: &Path) -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let base = format!("flight-{}", utc_stamp(secs));
    let mut id = base.clone();
    let mut n = 1;
    while log_file(dir, &id).exists() {
        n += 1;
        id = format!("{base}-{n}");
    }
    id
}

/// `YYYYMMDDTHHMMSSZ` for seconds since the Unix epoch (proleptic Gregorian calendar).
fn utc_stamp(unix_s: u64) -> String {
    let days = (unix_s / 86_400) as i64;
    let rem = unix_s % 86_400;
    // Howard Hinnant's civil-from-days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}{month:02}{day:02}T{:02}{:02}{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// A flight id is what [`new_flight_id`] makes: letters, digits and `-`, nothing that could
/// leave the directory.
pub fn valid_flight_id(id: &str) -> bool {
    !id.is_empty() && id.len() <= 64 && id.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-')
}

/// The flight logs in `dir`, oldest first. `ticks` leaves out a torn last line. Reads every
/// log whole; the API lists through a [`FlightIndex`], which reads only what was written since.
pub fn list_flights(dir: &Path) -> std::io::Result<Vec<FlightSummary>> {
    FlightIndex::default().list(dir)
}

/// The flight logs' summaries, kept between listings: a log is read once, and afterwards only
/// the bytes appended to it since (the current flight). Without it `GET /api/flights` read
/// every log on the card whole, a cost that grew with every flight kept: 58 one-minute flights
/// made each listing read about 60 MB, taken from the cores the loop runs on.
#[derive(Default)]
pub struct FlightIndex {
    counted: Mutex<HashMap<String, Counted>>,
    /// Bytes read from logs over the index's life (what it exists to keep small).
    read_bytes: AtomicU64,
}

/// What has been counted of one log file.
#[derive(Debug, Clone)]
struct Counted {
    /// The file (device and inode): another file under the same name is counted afresh.
    file: (u64, u64),
    /// The offset just past the last newline counted.
    through: u64,
    /// Non-blank lines in `..through`.
    lines: u64,
    /// The first tick's clock, seconds.
    first_time_s: Option<f64>,
    /// The last whole tick in `..through`.
    last: Option<LastTick>,
}

impl FlightIndex {
    /// The flight logs in `dir`, oldest first, as [`list_flights`] gives them.
    pub fn list(&self, dir: &Path) -> std::io::Result<Vec<FlightSummary>> {
        let files = flight_files(dir)?;
        let mut counted = self.counted.lock().unwrap_or_else(|e| e.into_inner());
        counted.retain(|id, _| files.iter().any(|(f, _)| f == id));
        let mut out = Vec::with_capacity(files.len());
        for (id, path) in files {
            let previous = counted.get(&id).cloned();
            match self.count(&path, previous) {
                Ok((summary_ticks, bytes, now, tail)) => {
                    let first = now.first_time_s.or(tail.as_ref().map(|t| t.time_s));
                    let last = tail.or(now.last.clone());
                    out.push(FlightSummary {
                        started_utc: started_utc(&id),
                        duration_s: first.zip(last.as_ref()).map(|(t0, l)| l.time_s - t0),
                        pad: last.as_ref().and_then(|l| l.pad.clone()),
                        outcome: match last.as_ref().map(|l| l.mode) {
                            None => FlightOutcome::Empty,
                            Some(alight_core::Mode::Landed) => FlightOutcome::Landed,
                            Some(alight_core::Mode::Aborted) => FlightOutcome::Aborted,
                            Some(_) => FlightOutcome::Unfinished,
                        },
                        abort_reason: last.as_ref().and_then(|l| l.abort_reason),
                        id: id.clone(),
                        bytes,
                        ticks: summary_ticks,
                    });
                    counted.insert(id, now);
                }
                // Deleted (by the budget) between the listing and the read.
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                    counted.remove(&id);
                }
                Err(e) => return Err(e),
            }
        }
        Ok(out)
    }

    /// The log's ticks and length, reading from where `previous` stopped when it is the same
    /// file and has not shrunk; and its last tick when that is the whole line after the last
    /// newline (still being written: not kept in the returned [`Counted`]).
    fn count(
        &self,
        path: &Path,
        previous: Option<Counted>,
    ) -> std::io::Result<(u64, u64, Counted, Option<LastTick>)> {
        use std::io::{Read, Seek, SeekFrom};
        use std::os::unix::fs::MetadataExt;
        let mut f = File::open(path)?;
        let meta = f.metadata()?;
        let file = (meta.dev(), meta.ino());
        let len = meta.len();
        let mut c = match previous {
            Some(c) if c.file == file && c.through <= len => c,
            _ => Counted {
                file,
                through: 0,
                lines: 0,
                first_time_s: None,
                last: None,
            },
        };
        f.seek(SeekFrom::Start(c.through))?;
        let mut fresh = Vec::new();
        f.take(len - c.through).read_to_end(&mut fresh)?;
        self.read_bytes
            .fetch_add(fresh.len() as u64, Ordering::Relaxed);
        let ended = fresh
            .iter()
            .rposition(|b| *b == b'\n')
            .map_or(0, |newline| newline + 1);
        c.lines += non_blank_lines(&fresh[..ended]);
        if c.through == 0 && starts_with_header(&fresh[..ended]) {
            c.lines -= 1;
        }
        if c.first_time_s.is_none() {
            c.first_time_s = first_tick(&fresh[..ended]).map(|t| t.time_s);
        }
        if let Some(last) = last_tick(&fresh[..ended]) {
            c.last = Some(last);
        }
        c.through += ended as u64;
        // The text after the last newline: a line still being written counts if it is whole.
        let (tail, _) = without_torn_line(&fresh[ended..]);
        let tail_tick = last_tick(tail);
        Ok((
            c.lines + non_blank_lines(tail),
            c.through + fresh.len() as u64 - ended as u64,
            c,
            tail_tick,
        ))
    }
}

/// Whether the log's first non-blank line is its header (a `version` first, as
/// [`FlightHeader`] is written), which is not a tick.
pub fn starts_with_header(bytes: &[u8]) -> bool {
    bytes
        .split(|b| *b == b'\n')
        .find(|l| !l.iter().all(u8::is_ascii_whitespace))
        .is_some_and(|l| l.trim_ascii_start().starts_with(b"{\"version\""))
}

/// One JSON line.
fn write_line(w: &mut impl Write, value: &impl Serialize) -> std::io::Result<()> {
    serde_json::to_writer(&mut *w, value)?;
    w.write_all(b"\n")
}

/// The first line of `bytes` that reads as a tick (the header does not).
fn first_tick(bytes: &[u8]) -> Option<LastTick> {
    bytes
        .split(|b| *b == b'\n')
        .find_map(|l| serde_json::from_slice(l).ok())
}

/// The last line of `bytes` that reads as a tick.
fn last_tick(bytes: &[u8]) -> Option<LastTick> {
    bytes
        .rsplit(|b| *b == b'\n')
        .find_map(|l| serde_json::from_slice(l).ok())
}

/// `flight-YYYYMMDDTHHMMSSZ[-N]` as ISO 8601 (`YYYY-MM-DDTHH:MM:SSZ`).
fn started_utc(id: &str) -> Option<String> {
    let stamp = id.strip_prefix("flight-")?.get(..16)?;
    let b = stamp.as_bytes();
    let digits = |r: std::ops::Range<usize>| b[r].iter().all(u8::is_ascii_digit);
    (digits(0..8) && b[8] == b'T' && digits(9..15) && b[15] == b'Z').then(|| {
        format!(
            "{}-{}-{}T{}:{}:{}Z",
            &stamp[0..4],
            &stamp[4..6],
            &stamp[6..8],
            &stamp[9..11],
            &stamp[11..13],
            &stamp[13..15]
        )
    })
}

/// Lines of `bytes` with something other than whitespace in them.
fn non_blank_lines(bytes: &[u8]) -> u64 {
    bytes
        .split(|b| *b == b'\n')
        .filter(|l| !l.iter().all(u8::is_ascii_whitespace))
        .count() as u64
}

/// A flight log's text up to its last complete line ([`without_torn_line`]; a torn line left
/// out is logged as a warning), for `alight plot` and `alight replay`.
pub fn read_complete_lines(path: &Path) -> std::io::Result<String> {
    let bytes = std::fs::read(path)?;
    let (lines, torn) = without_torn_line(&bytes);
    if torn > 0 {
        tracing::warn!(path = %path.display(), torn_bytes = torn, "the flight log ends in a torn line (the writer was cut off): it is left out");
    }
    let text = std::str::from_utf8(lines)
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e))?;
    Ok(text.to_string())
}

/// A flight log's bytes without a torn last line, and the torn line's length. The writer ends
/// every line with a newline, so text after the last newline that is not a JSON value was cut
/// short: the process was killed, or the disk filled, while writing it. Every reader (the API,
/// `alight plot`, replay) reads the log through this and warns about what it leaves out.
pub fn without_torn_line(bytes: &[u8]) -> (&[u8], usize) {
    let start = bytes
        .iter()
        .rposition(|b| *b == b'\n')
        .map_or(0, |newline| newline + 1);
    let tail = &bytes[start..];
    if tail.iter().all(u8::is_ascii_whitespace)
        || serde_json::from_slice::<serde::de::IgnoredAny>(tail).is_ok()
    {
        (bytes, 0)
    } else {
        (&bytes[..start], tail.len())
    }
}

/// The flight log files in `dir` as `(id, path)`, oldest first: by the start time in the id,
/// then by the `-N` of flights started in the same second.
fn flight_files(dir: &Path) -> std::io::Result<Vec<(String, PathBuf)>> {
    let mut out = Vec::new();
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(out),
        Err(e) => return Err(e),
    };
    for entry in entries {
        let entry = entry?;
        let name = entry.file_name();
        let Some(id) = name.to_str().and_then(|n| n.strip_suffix(".jsonl")) else {
            continue;
        };
        if !valid_flight_id(id) {
            continue;
        }
        out.push((id.to_string(), entry.path()));
    }
    out.sort_by(|(a, _), (b, _)| age_key(a).cmp(&age_key(b)));
    Ok(out)
}

/// `flight-20261212T134505Z-10` -> `("flight-20261212T134505Z", 10)`; no suffix is 1.
fn age_key(id: &str) -> (&str, u64) {
    match id.rsplit_once('-') {
        Some((base, n)) if base.ends_with('Z') => match n.parse() {
            Ok(n) => (base, n),
            Err(_) => (id, 1),
        },
        _ => (id, 1),
    }
}

/// The path of flight `id` in `dir`, if the id is well formed.
pub fn flight_path(dir: &Path, id: &str) -> Option<PathBuf> {
    valid_flight_id(id).then(|| log_file(dir, id))
}

/// Where flight `id`'s log is in `dir`.
fn log_file(dir: &Path, id: &str) -> PathBuf {
    dir.join(format!("{id}.jsonl"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use alight_autopilot::FLIGHT_LOG_VERSION;

    const NO_LIMIT: RecorderConfig = RecorderConfig {
        max_total_bytes: u64::MAX,
        min_free_bytes: 0,
    };

    fn budget(max_total_bytes: u64, min_free_bytes: u64) -> RecorderConfig {
        RecorderConfig {
            max_total_bytes,
            min_free_bytes,
        }
    }

    fn flights(sizes: &[(&str, u64)]) -> Vec<(String, u64)> {
        sizes.iter().map(|(id, b)| (id.to_string(), *b)).collect()
    }

    #[test]
    fn the_budget_deletes_the_oldest_first_and_never_the_current_flight() {
        let f = flights(&[("a", 400), ("b", 400), ("c", 400), ("now", 300)]);
        let free = 1_000_000;
        // Within budget: nothing.
        let p = prune(&f, Some("now"), free, budget(1_500, 0));
        assert_eq!(p.delete, Vec::<String>::new());
        assert!(p.write_current);
        // 1500 over 1000: the two oldest go, 700 left.
        let p = prune(&f, Some("now"), free, budget(1_000, 0));
        assert_eq!(p.delete, ["a", "b"]);
        // A budget smaller than the current flight: every other log goes, the current stays
        // and is still written (the floor holds).
        let p = prune(&f, Some("now"), free, budget(100, 0));
        assert_eq!(p.delete, ["a", "b", "c"]);
        assert!(p.write_current);
        // The current flight is skipped wherever it sorts.
        let p = prune(&f, Some("a"), free, budget(1_000, 0));
        assert_eq!(p.delete, ["b", "c"]);
    }

    #[test]
    fn a_torn_last_line_is_left_out_and_complete_lines_are_kept() {
        let two = b"{\"tick\":0}\n{\"tick\":1}\n";
        assert_eq!(without_torn_line(two), (&two[..], 0));
        let torn = [&two[..], b"{\"tick\":2,\"mo"].concat();
        assert_eq!(without_torn_line(&torn), (&two[..], 13));
        // A last line whose newline was not written yet is whole.
        let unended = [&two[..], b"{\"tick\":2}"].concat();
        assert_eq!(without_torn_line(&unended), (&unended[..], 0));
        assert_eq!(without_torn_line(b"{\"ti"), (&b""[..], 4));
        assert_eq!(without_torn_line(b""), (&b""[..], 0));

        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("flight-20261223T120000Z.jsonl"), &torn).unwrap();
        std::fs::write(dir.path().join("flight-20261223T130000Z.jsonl"), &unended).unwrap();
        let listed = list_flights(dir.path()).unwrap();
        let ticks: Vec<u64> = listed.iter().map(|f| f.ticks).collect();
        assert_eq!(ticks, [2, 3]);
        assert_eq!(listed[0].bytes, torn.len() as u64);
    }

    #[test]
    fn a_listing_says_when_where_how_long_and_how_each_flight_ended() {
        let dir = tempfile::tempdir().unwrap();
        let id = "flight-20261224T183005Z-2";
        let path = dir.path().join(format!("{id}.jsonl"));
        let tick = |t: f64, mode: &str, extra: &str| {
            format!("{{\"time_s\":{t},\"mode\":\"{mode}\",\"pad\":\"active-ir\"{extra}}}\n")
        };
        std::fs::write(&path, "{\"version\":1}\n").unwrap();
        let index = FlightIndex::default();
        let one = |index: &FlightIndex| index.list(dir.path()).unwrap().remove(0);
        let f = one(&index);
        assert_eq!(
            (f.ticks, f.outcome, f.duration_s),
            (0, FlightOutcome::Empty, None)
        );
        assert_eq!(f.started_utc.as_deref(), Some("2026-12-24T18:30:05Z"));
        let mut file = std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .unwrap();
        file.write_all(tick(12.5, "static_search", "").as_bytes())
            .unwrap();
        file.write_all(tick(40.0, "descent", "").as_bytes())
            .unwrap();
        let f = one(&index);
        assert_eq!((f.ticks, f.outcome), (2, FlightOutcome::Unfinished));
        assert_eq!(
            (f.duration_s, f.pad.as_deref()),
            (Some(27.5), Some("active-ir"))
        );
        // The last line, still without its newline, is the flight's end.
        let aborted = tick(41.0, "aborted", ",\"abort_reason\":\"pilot_override\"");
        file.write_all(aborted.trim_end().as_bytes()).unwrap();
        let f = one(&index);
        assert_eq!((f.ticks, f.outcome), (3, FlightOutcome::Aborted));
        assert_eq!(f.abort_reason, Some(AbortReason::PilotOverride));
        assert_eq!(f.duration_s, Some(28.5));
        file.write_all(b"\n").unwrap();
        let ended = FlightSummary {
            bytes: f.bytes + 1,
            ..f
        };
        assert_eq!(one(&index), ended, "the same, read incrementally");
        assert_eq!(one(&FlightIndex::default()), ended, "and read whole");
        assert_eq!(started_utc("flight-2026122T183005Z"), None);
        assert_eq!(started_utc("notes"), None);
    }

    #[test]
    fn the_index_reads_a_log_once_and_then_only_what_was_appended() {
        let dir = tempfile::tempdir().unwrap();
        let old = dir.path().join("flight-20261223T120000Z.jsonl");
        let now = dir.path().join("flight-20261223T130000Z.jsonl");
        let line = |t: u64| format!("{{\"tick\":{t}}}\n");
        let lines = |r: std::ops::Range<u64>| r.map(line).collect::<String>();
        // The old log has a header (not a tick), the current one is from before headers.
        let header = "{\"version\":1,\"pads\":[]}\n";
        std::fs::write(&old, format!("{header}{}", lines(0..100))).unwrap();
        std::fs::write(&now, lines(0..10)).unwrap();
        let index = FlightIndex::default();
        let read = || index.read_bytes.load(Ordering::Relaxed);
        let listed = |index: &FlightIndex| {
            let got = index.list(dir.path()).unwrap();
            assert_eq!(
                got,
                list_flights(dir.path()).unwrap(),
                "as a whole read gives it"
            );
            got.iter().map(|f| f.ticks).collect::<Vec<u64>>()
        };
        assert_eq!(listed(&index), [100, 10]);
        let whole = read();
        assert_eq!(
            whole,
            (header.len() + lines(0..100).len() + lines(0..10).len()) as u64
        );

        // The current flight grows, and its last line is still being written.
        let mut f = std::fs::OpenOptions::new().append(true).open(&now).unwrap();
        f.write_all(lines(10..15).as_bytes()).unwrap();
        let (torn, rest) = (&b"{\"tick\":15,\"mo"[..], &b"de\":\"descent\"}"[..]);
        f.write_all(torn).unwrap();
        assert_eq!(listed(&index), [100, 15], "a torn line is not a tick");
        let appended = (lines(10..15).len() + torn.len()) as u64;
        assert_eq!(read() - whole, appended, "only the new bytes are read");
        f.write_all(rest).unwrap();
        assert_eq!(
            listed(&index),
            [100, 16],
            "a whole line without its newline is one"
        );
        f.write_all(b"\n").unwrap();
        assert_eq!(listed(&index), [100, 16]);
        assert_eq!(
            read() - whole - appended,
            2 * (torn.len() + rest.len()) as u64 + 1,
            "the unended line is read again"
        );
        let before = read();
        assert_eq!(listed(&index), [100, 16]);
        assert_eq!(read(), before, "nothing new, nothing read");

        // The budget deletes the old log; another file takes the current one's name.
        std::fs::remove_file(&old).unwrap();
        std::fs::remove_file(&now).unwrap();
        std::fs::write(&now, lines(0..40)).unwrap();
        assert_eq!(listed(&index), [40]);
        assert_eq!(index.counted.lock().unwrap().len(), 1);
    }

    #[test]
    fn the_free_space_floor_deletes_old_logs_then_stops_the_current_one() {
        let f = flights(&[("a", 400), ("b", 400), ("now", 300)]);
        // 300 free, floor 600: deleting "a" frees 400, enough.
        let p = prune(&f, Some("now"), 300, budget(u64::MAX, 600));
        assert_eq!(p.delete, ["a"]);
        assert!(p.write_current);
        // Floor 2000: every old log goes and it is still not enough.
        let p = prune(&f, Some("now"), 300, budget(u64::MAX, 2_000));
        assert_eq!(p.delete, ["a", "b"]);
        assert!(!p.write_current);
        // Nothing but the current flight: nothing to delete, not written.
        let p = prune(&f[2..], Some("now"), 300, budget(u64::MAX, 2_000));
        assert!(p.delete.is_empty());
        assert!(!p.write_current);
        // Space back: written again.
        assert!(prune(&f[2..], Some("now"), 5_000, budget(u64::MAX, 2_000)).write_current);
    }

    #[test]
    fn flights_of_one_second_sort_by_their_number() {
        let dir = tempfile::tempdir().unwrap();
        for id in [
            "flight-20261212T134505Z-10",
            "flight-20261212T134505Z-2",
            "flight-20261212T134506Z",
            "flight-20261212T134505Z",
        ] {
            std::fs::write(dir.path().join(format!("{id}.jsonl")), "{}\n").unwrap();
        }
        let ids: Vec<String> = flight_files(dir.path())
            .unwrap()
            .into_iter()
            .map(|(id, _)| id)
            .collect();
        assert_eq!(
            ids,
            [
                "flight-20261212T134505Z",
                "flight-20261212T134505Z-2",
                "flight-20261212T134505Z-10",
                "flight-20261212T134506Z",
            ]
        );
    }

    #[test]
    fn the_recorder_keeps_its_budget_at_the_start_and_while_a_flight_grows() {
        let dir = tempfile::tempdir().expect("temp dir");
        // Sizes in lines of this flight (the longest) and its header.
        let line = |i| {
            let l = LogLine {
                tick: i,
                record: record(true, i),
                events: vec![],
            };
            serde_json::to_string(&l.to_json().unwrap()).unwrap().len() as u64 + 1
        };
        let l = line(3 * CHECK_EVERY_LINES);
        let header_bytes = serde_json::to_string(&header()).unwrap().len() as u64 + 1;
        let old = ["flight-20200101T000000Z", "flight-20200102T000000Z"];
        let old_lines = 3 * CHECK_EVERY_LINES;
        for id in old {
            let bytes = vec![b'x'; (old_lines * l) as usize];
            std::fs::write(dir.path().join(format!("{id}.jsonl")), bytes).unwrap();
        }
        let metrics = Arc::new(Metrics::default());
        // Both old logs fit at the start (1200 lines of 1300); the flight's own lines push them
        // over at the first check (1400), and the oldest goes; the rest of the flight fits.
        let max_total_bytes = (2 * old_lines + CHECK_EVERY_LINES / 2) * l + header_bytes;
        let mut rec = Recorder::start(
            dir.path().to_path_buf(),
            budget(max_total_bytes, 0),
            metrics.clone(),
        )
        .unwrap();
        for i in 0..(3 * CHECK_EVERY_LINES) {
            rec.tick(record(true, i), vec![], header);
        }
        rec.tick(record(false, 0), vec![], header);
        rec.close();
        let ids: Vec<String> = list_flights(dir.path())
            .unwrap()
            .into_iter()
            .map(|f| f.id)
            .collect();
        assert_eq!(ids.len(), 2, "{ids:?}");
        assert_eq!(ids[0], old[1], "the oldest log went first");
        assert_eq!(metrics.recorder_deleted.load(Ordering::Relaxed), 1);
        let current = list_flights(dir.path()).unwrap().pop().unwrap();
        assert_eq!(
            current.ticks,
            3 * CHECK_EVERY_LINES + 1,
            "the current flight is whole"
        );
        assert_eq!(metrics.recorder_below_floor.load(Ordering::Relaxed), 0);

        // A new flight with a budget under the last one's size: the earlier logs go at its
        // start.
        let mut rec =
            Recorder::start(dir.path().to_path_buf(), budget(1_000, 0), metrics.clone()).unwrap();
        rec.tick(record(true, 0), vec![], header);
        rec.tick(record(false, 1), vec![], header);
        rec.close();
        let left = list_flights(dir.path()).unwrap();
        assert_eq!(left.len(), 1, "{left:?}");
        assert_eq!(left[0].ticks, 2);
        assert_eq!(metrics.recorder_deleted.load(Ordering::Relaxed), 3);
    }

    #[test]
    fn free_space_is_read_from_the_file_system() {
        let dir = tempfile::tempdir().unwrap();
        assert!(free_bytes(dir.path()).unwrap() > 0);
        assert!(free_bytes(&dir.path().join("missing")).is_err());
    }

    fn header() -> FlightHeader {
        let pad = alight_core::PadLayout {
            id: "visual".into(),
            name: "visual".into(),
            tags: vec![alight_core::PadTag {
                id: 564,
                family: alight_core::TagFamily::Tag36h11,
                scale: 1.0,
                offset: [0.0, 0.0],
            }],
            invert: alight_core::Inversion::default(),
            sensor: alight_core::Sensor::Wide,
            yaw_offset_deg: 0.0,
        };
        let cfg = alight_autopilot::LoopConfig::new(
            alight_core::PolicyParams::default(),
            alight_core::CameraRig::h20t(),
            pad,
        );
        FlightHeader::new(&cfg, [])
    }

    /// Tick `i`'s record: its clock is `i` seconds; its own event is a lost link.
    fn record(armed: bool, i: u64) -> Arc<TickRecord> {
        use alight_autopilot::{CommandRecord, LoopEvent, PolicyStep, VehicleRecord};
        use alight_core::{Command, Mode, Observation};
        let mode = if armed { Mode::Approach } else { Mode::Idle };
        Arc::new(TickRecord {
            time_s: i as f64,
            mode,
            armed,
            pad: "visual".into(),
            sensor: None,
            zoom: 2.0,
            angles: None,
            detection: None,
            estimate: None,
            estimate_update: None,
            command: CommandRecord {
                forward: 0.0,
                right: 0.0,
                up: 0.0,
                yaw: 0.0,
                gimbal: None,
                zoom: None,
                stream: None,
                land: false,
            },
            vehicle: VehicleRecord {
                on_ground: false,
                authority: armed,
                link: true,
            },
            events: vec![LoopEvent::LinkLost],
            abort_reason: None,
            faults: Vec::new(),
            policy: PolicyStep {
                now: std::time::Duration::from_secs(i),
                restarted: false,
                observation: Observation::default(),
                command: Command::hover(mode),
            },
        })
    }

    #[test]
    fn utc_stamp_matches_known_dates() {
        assert_eq!(utc_stamp(0), "19700101T000000Z");
        assert_eq!(utc_stamp(951_782_400), "20000229T000000Z");
        assert_eq!(utc_stamp(1_797_083_105), "20261212T134505Z");
    }

    #[test]
    fn flight_ids_cannot_escape_the_directory() {
        assert!(valid_flight_id("flight-20261212T134505Z-2"));
        for bad in ["", "../etc/passwd", "a/b", "a.b", "x\0", &"a".repeat(65)] {
            assert!(!valid_flight_id(bad), "{bad:?}");
        }
    }

    fn select_pad_99() -> Event {
        use crate::event::{OperatorAction, ServiceEvent};
        Event::Service(ServiceEvent::Operator(OperatorAction::SelectPad {
            id: "p99".into(),
        }))
    }

    #[test]
    fn one_file_per_armed_flight_with_every_tick() {
        let dir = tempfile::tempdir().expect("temp dir");
        let metrics = Arc::new(Metrics::default());
        let mut rec = Recorder::start(dir.path().to_path_buf(), NO_LIMIT, metrics.clone()).unwrap();
        // Idle ticks are not recorded.
        rec.tick(record(false, 0), vec![], header);
        assert!(rec.current_flight().is_none());
        for i in 1..=10 {
            rec.tick(record(true, i), vec![], header);
        }
        rec.tick(record(false, 11), vec![select_pad_99()], header);
        assert!(rec.current_flight().is_none());
        rec.tick(record(false, 12), vec![], header);
        rec.close();
        let flights = list_flights(dir.path()).unwrap();
        assert_eq!(flights.len(), 1);
        assert_eq!(flights[0].ticks, 11);
        let text =
            std::fs::read_to_string(flight_path(dir.path(), &flights[0].id).unwrap()).unwrap();
        let lines: Vec<serde_json::Value> = text
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        let first: FlightHeader = serde_json::from_value(lines[0].clone()).unwrap();
        assert_eq!(first, header(), "the first line is the flight's header");
        assert_eq!(first.version, FLIGHT_LOG_VERSION);
        for (n, l) in lines[1..].iter().enumerate() {
            assert_eq!(l["tick"], n as u64);
        }
        assert_eq!(lines[4]["time_s"], 4.0, "the record's own fields are kept");
        assert_eq!(
            lines[11]["events"],
            serde_json::json!([{"kind": "operator", "action": "select_pad", "id": "p99"}]),
            "events are every event of the tick as the runner gave them"
        );
        assert_eq!(metrics.recorder_dropped.load(Ordering::Relaxed), 0);
    }

    #[test]
    fn listing_a_missing_directory_is_empty() {
        let dir = tempfile::tempdir().unwrap();
        assert!(list_flights(&dir.path().join("none")).unwrap().is_empty());
    }
}
