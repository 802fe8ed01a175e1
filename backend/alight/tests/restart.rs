//! `alight serve` killed with SIGKILL during a landing, in three modes (aiming the camera at a
//! pad just found, approaching, committed to the landing): the flight log reads up to its last complete line, through the
//! readers (`alight plot`'s and the API's), and the service started again comes up idle and
//! never takes authority or commands motion until it is armed again.
//!
//! The service runs as a separate process on a copy of `config/`, at 4x real time, on
//! 127.0.0.1 with a port the kernel picks. Every wait is on a condition with a deadline.

use alight_service::recorder::{list_flights, without_torn_line};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

const TOKEN: &str = "a-token-for-the-restart-test-0123456789";

/// Generous for a loaded 2-core machine: the whole landing takes about 25 s of wall time.
const LIMIT: Duration = Duration::from_secs(600);

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("mkdir");
    for entry in std::fs::read_dir(from).expect("list") {
        let entry = entry.expect("entry");
        let target = to.join(entry.file_name());
        if entry.file_type().expect("type").is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), target).expect("copy");
        }
    }
}

/// A running `alight serve` and its address.
struct Served {
    child: Child,
    addr: String,
}

impl Served {
    fn start(root: &Path) -> Served {
        let mut child = Command::new(env!("CARGO_BIN_EXE_alight"))
            .current_dir(root)
            .args(["serve", "--listen", "127.0.0.1:0", "--time-scale", "4"])
            .env("ALIGHT_TOKEN", TOKEN)
            .env_remove("RUST_LOG")
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("start alight serve");
        let stdout = child.stdout.take().expect("stdout");
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            // Reads to the end so that the service never blocks on a full pipe.
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
        let deadline = Instant::now() + LIMIT;
        let addr = loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let line = rx
                .recv_timeout(left)
                .expect("`alight serve` prints where it serves");
            if let Some(url) = line.strip_prefix("alight serving on http://") {
                break url.trim().to_string();
            }
        };
        Served { child, addr }
    }

    /// One HTTP/1.1 request; returns the status and the body.
    fn request(&self, method: &str, path: &str) -> (u16, String) {
        let mut s = TcpStream::connect(&self.addr).expect("connect");
        s.set_read_timeout(Some(Duration::from_secs(60)))
            .expect("timeout");
        write!(
            s,
            "{method} {path} HTTP/1.1\r\nHost: {}\r\nAuthorization: Bearer {TOKEN}\r\n\
             Content-Length: 0\r\nConnection: close\r\n\r\n",
            self.addr
        )
        .expect("send");
        let mut text = String::new();
        s.read_to_string(&mut text).expect("response");
        let (head, body) = text.split_once("\r\n\r\n").expect("HTTP response");
        assert!(
            !head
                .to_ascii_lowercase()
                .contains("transfer-encoding: chunked"),
            "{head}"
        );
        let status = head
            .split(' ')
            .nth(1)
            .and_then(|c| c.parse().ok())
            .expect("status code");
        (status, body.to_string())
    }

    fn status(&self) -> serde_json::Value {
        let (code, body) = self.request("GET", "/api/status");
        assert_eq!(code, 200, "{body}");
        serde_json::from_str(&body).expect("status JSON")
    }

    /// SIGKILL, and reap.
    fn kill(mut self) {
        self.child.kill().expect("SIGKILL");
        self.child.wait().expect("reap");
    }
}

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The mode of the last complete line of the log, if it has one.
fn last_mode(log: &Path) -> Option<String> {
    let bytes = std::fs::read(log).ok()?;
    let (lines, _) = without_torn_line(&bytes);
    let last = lines.split(|b| *b == b'\n').rfind(|l| !l.is_empty())?;
    let v: serde_json::Value = serde_json::from_slice(last).ok()?;
    v["mode"].as_str().map(str::to_string)
}

/// Idle, unarmed, without authority, commanding nothing.
fn assert_idle(status: &serde_json::Value) {
    assert_eq!(status["mode"], "idle", "{status}");
    assert_eq!(status["armed"], false, "{status}");
    assert_eq!(status["vehicle"]["authority"], false, "{status}");
    for k in ["forward", "right", "up", "yaw"] {
        assert_eq!(status["command"][k].as_f64(), Some(0.0), "{k}: {status}");
    }
}

#[test]
fn a_killed_service_leaves_readable_logs_and_restarts_idle() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    copy_dir(&repo.join("config"), &tmp.path().join("config"));
    let flights = tmp.path().join("data/flights");

    let mut killed = Vec::new();
    for target in ["aim_camera", "approach", "commit"] {
        let served = Served::start(tmp.path());
        // Up idle, and still so a second of loop time later: the restart took nothing over.
        let first = served.status();
        assert_idle(&first);
        let t0 = first["time_s"].as_f64().expect("time_s");
        let deadline = Instant::now() + LIMIT;
        let later = loop {
            let st = served.status();
            if st["time_s"].as_f64().is_some_and(|t| t > t0 + 1.0) {
                break st;
            }
            assert!(Instant::now() < deadline, "the loop did not tick: {st}");
            std::thread::sleep(Duration::from_millis(50));
        };
        assert_idle(&later);
        assert_eq!(later["recorder_fault"], serde_json::Value::Null, "{later}");

        let logs_before = list_flights(&flights).map_or(0, |f| f.len());
        let (code, body) = served.request("POST", "/api/arm");
        assert_eq!(code, 200, "arm: {body}");
        let deadline = Instant::now() + LIMIT;
        let log = loop {
            let listed = list_flights(&flights).unwrap_or_default();
            let log = listed
                .get(logs_before..)
                .and_then(|new| new.last())
                .map(|f| flights.join(format!("{}.jsonl", f.id)));
            let mode = log.as_deref().and_then(last_mode);
            if let Some(log) = log.filter(|_| mode.as_deref() == Some(target)) {
                break log;
            }
            assert!(
                Instant::now() < deadline && !matches!(mode.as_deref(), Some("landed" | "aborted")),
                "no {target} in the flight log; last {mode:?}"
            );
            std::thread::sleep(Duration::from_millis(20));
        };
        served.kill();
        killed.push((target, log));
    }

    // The logs read to their last complete line: a header, then every line a tick record,
    // numbered from 0; and a killed flight replays as far as it was written.
    let mut ticks = Vec::new();
    for (target, log) in &killed {
        let bytes = std::fs::read(log).expect("log");
        let (lines, _) = without_torn_line(&bytes);
        let mut records: Vec<serde_json::Value> = lines
            .split(|b| *b == b'\n')
            .filter(|l| !l.is_empty())
            .map(|l| serde_json::from_slice(l).expect("a complete line is JSON"))
            .collect();
        let header = records.remove(0);
        assert_eq!(
            header["version"],
            alight_autopilot::FLIGHT_LOG_VERSION,
            "{target}"
        );
        let text = std::str::from_utf8(lines).expect("UTF-8");
        let (header, replayable) = alight_autopilot::read_log(text).expect("replayable");
        let replay = alight_autopilot::replay(&header, header.policy, &replayable).expect("replay");
        assert_eq!(
            (replay.ticks, replay.differing_ticks),
            (records.len(), 0),
            "{target}"
        );
        for (n, r) in records.iter().enumerate() {
            assert_eq!(r["tick"].as_u64(), Some(n as u64), "{target}: {r}");
        }
        assert!(
            records.iter().any(|r| r["mode"] == *target),
            "{target} recorded"
        );
        let samples = alight_service::plot::read_flight(log).expect("plot reads it");
        assert_eq!(samples.len(), records.len(), "{target}");
        ticks.push(records.len() as u64);
    }

    // And the service started once more lists and serves them.
    let served = Served::start(tmp.path());
    assert_idle(&served.status());
    let (code, body) = served.request("GET", "/api/flights");
    assert_eq!(code, 200, "{body}");
    let list: serde_json::Value = serde_json::from_str(&body).expect("flights JSON");
    let listed: Vec<u64> = list["flights"]
        .as_array()
        .expect("flights")
        .iter()
        .map(|f| f["ticks"].as_u64().expect("ticks"))
        .collect();
    assert_eq!(listed, ticks, "{list}");
    let id = list["flights"][2]["id"].as_str().expect("id");
    let (code, body) = served.request("GET", &format!("/api/flights/{id}"));
    assert_eq!(code, 200);
    assert_eq!(
        body.lines().count() as u64,
        ticks[2] + 1,
        "the header and every tick"
    );
    served.kill();
}
