//! `alight sim` as a process: a batch flown on several threads, and in shards joined by
//! `alight sim merge`, gives the same landings as one thread in one piece.

use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn alight(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_alight"))
        .current_dir(repo())
        .args(args)
        .output()
        .expect("run alight");
    assert!(
        out.status.success(),
        "alight {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8")
}

/// The output without its wall-clock figures (the only part that may differ between runs).
fn without_wall_clock(json: &str) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(json.trim()).expect("json");
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(m) => {
                m.remove("wall_s");
                m.remove("real_time_factor");
                m.values_mut().for_each(strip);
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    strip(&mut v);
    v
}

#[test]
fn shards_merged_and_parallel_runs_equal_one_sequential_batch() {
    let dir = tempfile::tempdir().expect("temp dir");
    let scenario = dir.path().join("short.toml");
    // Short landings with gusts, so the seeds matter: 12 s of a descent onto the visual pad.
    std::fs::write(
        &scenario,
        "name = \"short\"\nseed = 40\ntime_limit_s = 12\nconditions = \"realistic\"\n\
         [start]\ndistance_m = 3\naltitude_m = 8\nbearing_deg = 30\nheading_deg = 0\n\
         gimbal_pitch_deg = -70\n[pad]\nid = \"visual\"\nside_m = 1.0\n\
         [camera]\nsensor = \"wide\"\n[wind]\nmean_mps = 2\ngust_max_mps = 1.5\n",
    )
    .expect("write");
    let s = scenario.to_str().expect("path");
    let base = ["sim", s, "--runs", "3", "--json"];
    let sequential = alight(&[&base[..], &["--jobs", "1"]].concat());
    let parallel = alight(&[&base[..], &["--jobs", "3"]].concat());
    assert_eq!(
        without_wall_clock(&sequential),
        without_wall_clock(&parallel)
    );

    let mut files = Vec::new();
    for k in 1..=2 {
        let shard = format!("{k}/2");
        let out = alight(&[&base[..], &["--shard", &shard, "--jobs", "2"]].concat());
        let part: serde_json::Value = serde_json::from_str(out.trim()).expect("json");
        assert_eq!(part["shard"]["index"], k);
        let f = dir.path().join(format!("part{k}.json"));
        std::fs::write(&f, out).expect("write");
        files.push(f.to_str().expect("path").to_string());
    }
    let merged = alight(&["sim", "merge", &files[0], &files[1]]);
    assert_eq!(without_wall_clock(&merged), without_wall_clock(&sequential));
    let v = without_wall_clock(&merged);
    assert_eq!(v["runs"].as_array().map(Vec::len), Some(3));
    assert_eq!(v["conditions"], "realistic");

    // A missing shard is an input error that says so.
    let out = Command::new(env!("CARGO_BIN_EXE_alight"))
        .current_dir(repo())
        .args(["sim", "merge", &files[0]])
        .output()
        .expect("run alight");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("a shard is missing"), "{err}");
}

/// A flight through the MAVLink path at 2x (`alight sim --vehicle mavlink --log`) of the
/// scenario `text` named `name` at seed `seed`: its run in the JSON, and its log's text.
fn through_mavlink(name: &str, seed: u64, text: &str) -> (serde_json::Value, String) {
    let dir = tempfile::tempdir().expect("temp dir");
    let scenario = dir.path().join(format!("{name}.toml"));
    std::fs::write(&scenario, text).expect("write");
    let logs = dir.path().join("logs");
    let (s, l) = (scenario.to_str().unwrap(), logs.to_str().unwrap());
    let out = alight(&[
        "sim",
        s,
        "--vehicle",
        "mavlink",
        "--time-scale",
        "2",
        "--log",
        l,
        "--json",
    ]);
    let out: serde_json::Value = serde_json::from_str(out.trim()).expect("json");
    let log =
        std::fs::read_to_string(logs.join(format!("{name}-seed{seed}.jsonl"))).expect("the log");
    (out["runs"][0].clone(), log)
}

/// `--vehicle mavlink --log`: the flight through the MAVLink path (the simulated ArduCopter on
/// loopback UDP, the loop on the wall clock) writes the lock-step runs' log: a header, then one
/// line per tick with the world's truth, which `alight replay` reproduces exactly, ending in the
/// mode the run reports.
#[test]
fn a_flight_through_mavlink_writes_a_log_that_replays() {
    // 12 s of searching for, aiming at and approaching the IR pad (world time; 6 s at 2x).
    let (run, text) = through_mavlink(
        "short",
        3,
        "name = \"short\"\nseed = 3\ntime_limit_s = 12\n\
         [start]\ndistance_m = 10\naltitude_m = 15\nbearing_deg = 20\nheading_deg = 0\n\
         gimbal_pitch_deg = -60\n[pad]\nid = \"active-ir\"\nside_m = 1.0\nir = \"heated\"\n\
         [camera]\nsensor = \"ir\"\n",
    );
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect();
    assert_eq!(lines[0]["version"], alight_autopilot::FLIGHT_LOG_VERSION);
    let ticks = &lines[1..];
    // The loop ticks at 20 Hz of world time, however late a loaded machine makes some ticks.
    assert!(ticks.len() > 50, "{} ticks", ticks.len());
    assert!(
        ticks.iter().all(|t| t["truth"].is_object()),
        "truth on every tick"
    );
    let last_mode = run["modes"]
        .as_array()
        .and_then(|m| m.last())
        .map(|m| &m[1]);
    assert_eq!(last_mode, Some(&ticks[ticks.len() - 1]["mode"]), "{run}");
    let (header, replayable) = alight_autopilot::read_log(&text).expect("replayable");
    let replay = alight_autopilot::replay(&header, header.policy, &replayable).expect("replay");
    assert_eq!((replay.ticks, replay.differing_ticks), (ticks.len(), 0));
}

/// A visual landing through the MAVLink path: the simulated camera streams each sensor
/// separately, and the landing that starts on the zoom sensor switches to the wide stream
/// (MAV_CMD_VIDEO_STOP/START_STREAMING, the other URL opened) to commit, and lands on the pad.
#[test]
fn a_visual_landing_through_mavlink_switches_to_the_wide_stream() {
    // The visual pad 12 m away and 14 m up, on the zoom sensor at its lowest factor: about 55 s
    // of world time (28 s at 2x).
    let (run, text) = through_mavlink(
        "visual",
        7,
        "name = \"visual\"\nseed = 7\ntime_limit_s = 200\n\
         [start]\ndistance_m = 12\naltitude_m = 14\nbearing_deg = 40\nheading_deg = 40\n\
         gimbal_pitch_deg = -49.4\n[pad]\nid = \"visual\"\nside_m = 1.0\nyaw_deg = 75\n\
         [camera]\nsensor = \"zoom\"\nzoom = 2.0\n[wind]\nmean_mps = 2\ngust_max_mps = 1\n",
    );
    assert_eq!(run["outcome"], "landed", "{run}");
    assert_eq!(run["on_pad"], true, "{run}");
    let ticks: Vec<serde_json::Value> = text
        .lines()
        .skip(1)
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect();
    assert_eq!(ticks[0]["sensor"], "zoom");
    let commit = ticks
        .iter()
        .find(|t| t["mode"] == "commit")
        .unwrap_or_else(|| panic!("no commit: {run}"));
    assert_eq!(
        (&commit["sensor"], &commit["zoom"]),
        (&serde_json::json!("wide"), &serde_json::json!(1.0))
    );
    assert_eq!(
        commit["truth"]["sensor"], "wide",
        "the world's camera shows the wide sensor"
    );
}
