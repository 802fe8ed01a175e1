//! The flight recorder: one JSON-lines file per armed flight in the data directory.
//!
//! The loop thread hands each tick to a writer thread over a bounded channel with `try_send`, so
//! a slow disk can never block the loop: when the channel is full the line is dropped and
//! counted (`alight_recorder_dropped_total`). A flight starts at the tick that armed and ends
//! with the first tick that is no longer armed (Landed, Aborted), both included.

use crate::metrics::Metrics;
use serde::Serialize;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;

/// Lines the writer may fall behind before lines are dropped (about 3 minutes at 20 Hz).
const QUEUE_LINES: usize = 4096;

/// One line of a flight log: the loop's tick record with `events` replaced by every event of
/// the tick (the operator's requests as the service saw them, then the loop's) and `tick`, the
/// tick's number within the flight from 0. Built into JSON on the writer thread.
#[derive(Debug, Clone)]
pub struct LogLine {
    pub tick: u64,
    pub record: Arc<serde_json::Value>,
    pub events: Vec<Arc<serde_json::Value>>,
}

impl LogLine {
    /// The JSON object written as one line.
    pub fn to_json(&self) -> serde_json::Value {
        let events: Vec<serde_json::Value> = self.events.iter().map(|e| (**e).clone()).collect();
        let mut line = match self.record.as_ref() {
            serde_json::Value::Object(m) => m.clone(),
            other => {
                let mut m = serde_json::Map::new();
                m.insert("record".into(), other.clone());
                m
            }
        };
        line.insert("tick".into(), self.tick.into());
        line.insert("events".into(), events.into());
        serde_json::Value::Object(line)
    }
}

enum Message {
    Start { id: String },
    Line(LogLine),
    Finish,
}

/// A flight log on disk, as `GET /api/flights` lists it.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct FlightSummary {
    pub id: String,
    pub bytes: u64,
    /// Number of lines (ticks) in the log.
    pub ticks: u64,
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
    /// Start the writer thread; `dir` is created if needed.
    pub fn start(dir: PathBuf, metrics: Arc<Metrics>) -> std::io::Result<Recorder> {
        std::fs::create_dir_all(&dir)?;
        let (tx, rx) = sync_channel(QUEUE_LINES);
        let writer_dir = dir.clone();
        let writer = std::thread::Builder::new()
            .name("alight-recorder".into())
            .spawn(move || write_loop(&writer_dir, rx))?;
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

    /// Record one tick: starts a flight when `armed` becomes true, ends it (after writing this
    /// line) when it becomes false. Never blocks.
    pub fn tick(
        &mut self,
        armed: bool,
        record: Arc<serde_json::Value>,
        events: Vec<Arc<serde_json::Value>>,
    ) {
        if self.current.is_none() {
            if !armed {
                return;
            }
            let id = new_flight_id(&self.dir);
            self.send(Message::Start { id: id.clone() });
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

fn write_loop(dir: &Path, rx: Receiver<Message>) {
    let mut out: Option<(PathBuf, BufWriter<File>)> = None;
    for m in rx {
        match m {
            Message::Start { id } => {
                let path = dir.join(format!("{id}.jsonl"));
                match File::create(&path) {
                    Ok(f) => out = Some((path, BufWriter::new(f))),
                    Err(e) => {
                        tracing::error!(path = %path.display(), "cannot create flight log: {e}");
                        out = None;
                    }
                }
            }
            Message::Line(line) => {
                let Some((path, w)) = out.as_mut() else {
                    continue;
                };
                let written = serde_json::to_writer(&mut *w, &line.to_json())
                    .map_err(std::io::Error::from)
                    .and_then(|()| w.write_all(b"\n"))
                    .and_then(|()| w.flush());
                if let Err(e) = written {
                    tracing::error!(path = %path.display(), "flight log write failed: {e}");
                }
            }
            Message::Finish => {
                if let Some((path, mut w)) = out.take() {
                    if let Err(e) = w.flush().and_then(|()| w.get_ref().sync_all()) {
                        tracing::error!(path = %path.display(), "flight log sync failed: {e}");
                    }
                }
            }
        }
    }
    if let Some((_, mut w)) = out {
        let _ = w.flush();
    }
}

/// `flight-YYYYMMDDTHHMMSSZ`, with `-N` appended when that name is taken.
fn new_flight_id(dir: &Path) -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let base = format!("flight-{}", utc_stamp(secs));
    let mut id = base.clone();
    let mut n = 1;
    while dir.join(format!("{id}.jsonl")).exists() {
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

/// The flight logs in `dir`, oldest first.
pub fn list_flights(dir: &Path) -> std::io::Result<Vec<FlightSummary>> {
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
        let bytes = std::fs::read(entry.path())?;
        out.push(FlightSummary {
            id: id.to_string(),
            bytes: bytes.len() as u64,
            ticks: bytes.iter().filter(|b| **b == b'\n').count() as u64,
        });
    }
    out.sort_by(|a, b| a.id.cmp(&b.id));
    Ok(out)
}

/// The path of flight `id` in `dir`, if the id is well formed.
pub fn flight_path(dir: &Path, id: &str) -> Option<PathBuf> {
    valid_flight_id(id).then(|| dir.join(format!("{id}.jsonl")))
}

#[cfg(test)]
mod tests {
    use super::*;
    fn value(i: u64) -> Arc<serde_json::Value> {
        Arc::new(serde_json::json!({ "i": i, "events": [{ "kind": "loop" }] }))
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

    #[test]
    fn one_file_per_armed_flight_with_every_tick() {
        let dir = tempfile::tempdir().expect("temp dir");
        let metrics = Arc::new(Metrics::default());
        let mut rec = Recorder::start(dir.path().to_path_buf(), metrics.clone()).unwrap();
        // Idle ticks are not recorded.
        rec.tick(false, value(0), vec![]);
        assert!(rec.current_flight().is_none());
        for i in 1..=10 {
            rec.tick(true, value(i), vec![]);
        }
        rec.tick(false, value(11), vec![value(99)]);
        assert!(rec.current_flight().is_none());
        rec.tick(false, value(12), vec![]);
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
        for (n, l) in lines.iter().enumerate() {
            assert_eq!(l["tick"], n as u64);
        }
        assert_eq!(lines[3]["i"], 4, "the record's own fields are kept");
        assert_eq!(
            lines[10]["events"][0]["i"], 99,
            "events are the tick's events"
        );
        assert_eq!(metrics.recorder_dropped.load(Ordering::Relaxed), 0);
    }

    #[test]
    fn listing_a_missing_directory_is_empty() {
        let dir = tempfile::tempdir().unwrap();
        assert!(list_flights(&dir.path().join("none")).unwrap().is_empty());
    }
}
