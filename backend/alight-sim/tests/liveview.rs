//! The live view as the aircraft delivers it: late frames from the world at capture, stamped
//! as the PSDK backend stamps them, through H.264.

use alight_core::{DetectorSettings, GimbalCommand, PadLayout};
use alight_sim::{Hardware, Scenario, Sim};
use alight_vehicle::{Frame, PixelFormat, Vehicle};
use alight_vision::Detector;
use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

const DT: Duration = Duration::from_millis(50);

fn pads() -> BTreeMap<String, PadLayout> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/pads");
    alight_config::pad::load_pads_dir(&dir, &dir, "pads_dir").unwrap()
}

/// Above the pad looking down with the wide sensor (the pad about 140 px across); the pad is
/// thrown 2 m east at 1.0 s.
fn scenario(conditions: &str, liveview: &str) -> Scenario {
    let text = format!(
        r#"name = "lv"
conditions = "{conditions}"
seed = 11
time_limit_s = 60
[start]
distance_m = 0.5
altitude_m = 10
bearing_deg = 0
heading_deg = 0
gimbal_pitch_deg = -90
[pad]
id = "visual"
side_m = 1.0
[camera]
sensor = "wide"
[liveview]
{liveview}
[[faults]]
kind = "pad_moved"
at_s = 1.0
north_m = 0
east_m = 2
"#
    );
    Scenario::parse(&text, Path::new("lv.toml")).unwrap()
}

fn sim(s: &Scenario) -> Sim {
    Sim::new(s, Hardware::h20t(), pads()[&s.pad.id].clone()).unwrap()
}

/// Advance to `t` in control ticks, the gimbal panning all the while, telemetry read each tick.
fn run_to(sim: &mut Sim, t: Duration) {
    sim.gimbal(GimbalCommand::Speed {
        pan_dps: 10.0,
        tilt_dps: 0.0,
    })
    .unwrap();
    while sim.now() < t {
        sim.telemetry().unwrap();
        sim.advance(DT);
    }
}

fn pad_centre(sim: &Sim, frame: &Frame) -> Option<[f64; 2]> {
    let mut det = Detector::new(sim.layout(), &DetectorSettings::default()).unwrap();
    det.detect(frame).unwrap().pad.map(|p| p.center_px)
}

#[test]
fn a_frame_shows_the_world_at_capture_and_is_stamped_at_arrival_with_the_newest_gimbal() {
    let late = "latency_s = 0.25\nh264 = false\nstamping = \"arrival\"";
    let mut lv = sim(&scenario("ideal", late));
    let mut reference = sim(&scenario("ideal", ""));
    let arrival = Duration::from_millis(1100);
    let capture = Duration::from_millis(850);
    run_to(&mut reference, capture);
    let then = reference.render_now().unwrap();
    let corners_then = reference.pad_corners_px().unwrap();
    run_to(&mut reference, arrival);
    let now = reference.render_now().unwrap();

    run_to(&mut lv, arrival);
    // The newest telemetry: the one the loop read at the previous tick.
    let newest = lv.telemetry().unwrap();
    let frame = lv.latest_frame().expect("a frame arrives");
    assert_eq!(frame.captured_at, arrival, "stamped with its arrival");
    assert_eq!(
        frame.gimbal, newest.gimbal,
        "gimbal of the newest telemetry"
    );
    assert_ne!(frame.gimbal, then.gimbal, "not the gimbal at capture");
    assert_eq!(frame.format, PixelFormat::Gray8);
    assert!(
        frame.data == then.data,
        "the content is the world at capture (0.85 s)"
    );
    assert!(frame.data != now.data, "not the world at arrival");
    // Where the pad is: before the move (1.0 s), not after.
    let seen = pad_centre(&lv, &frame).expect("pad detected");
    let before = pad_centre(&reference, &then).unwrap();
    let after = pad_centre(&reference, &now).unwrap();
    assert!(
        (seen[0] - before[0]).abs() < 0.5 && (seen[0] - after[0]).abs() > 50.0,
        "pad at {seen:?}: before the move {before:?}, after {after:?}"
    );
    // The simulator's truth for that frame is the world at capture too.
    assert_eq!(lv.delivered_corners_px(), Some(corners_then));
    let corners_now = lv.pad_corners_px().unwrap();
    assert!(
        (corners_now[0][0] - corners_then[0][0]).abs() > 50.0,
        "the pad has moved since: {corners_now:?} vs {corners_then:?}"
    );
}

#[test]
fn frames_wait_for_their_latency_and_for_telemetry() {
    let mut s = sim(&scenario("realistic", "h264 = false\njitter_s = 0"));
    // Telemetry was read but nothing was captured 0.25 s ago yet.
    s.telemetry().unwrap();
    s.advance(DT);
    assert!(s.latest_frame().is_none(), "nothing captured 0.25 s ago");
    // Without any telemetry, the PSDK backend cannot place a frame and drops it.
    let mut s = sim(&scenario("realistic", "h264 = false\njitter_s = 0"));
    for _ in 0..10 {
        s.advance(DT);
    }
    assert!(s.latest_frame().is_none(), "no telemetry: dropped");
    s.telemetry().unwrap();
    s.advance(DT);
    assert!(s.latest_frame().is_some());
}

#[test]
fn h264_at_the_realistic_bitrate_changes_pixels_and_keeps_the_pad_detectable() {
    let mut real = sim(&scenario("realistic", "jitter_s = 0"));
    // The same realistic world without the codec: the only difference is H.264.
    let mut clean = sim(&scenario("realistic", "h264 = false\njitter_s = 0"));
    let mut frames = Vec::new();
    let mut wall = Vec::new();
    for k in 1..=12 {
        let t = Duration::from_millis(400 + 50 * k);
        run_to(&mut real, t);
        run_to(&mut clean, t);
        let start = Instant::now();
        let f = real.latest_frame().expect("a frame");
        wall.push(start.elapsed().as_secs_f64() * 1e3);
        frames.push((f, clean.latest_frame().expect("a clean frame")));
    }
    let (f, c) = frames.last().unwrap();
    assert_eq!(f.format, PixelFormat::I420, "what libavcodec delivers");
    assert_eq!((f.width, f.height, f.stride), (1920, 1080, 1920));
    assert_eq!(f.data.len(), 1920 * 1080 * 3 / 2);
    let n = 1920 * 1080;
    let diff: f64 = f.data[..n]
        .iter()
        .zip(&c.data[..n])
        .map(|(a, b)| f64::from(a.abs_diff(*b)))
        .sum::<f64>()
        / n as f64;
    let changed = f.data[..n]
        .iter()
        .zip(&c.data[..n])
        .filter(|(a, b)| a.abs_diff(**b) > 2)
        .count();
    eprintln!(
        "H.264 at 4 Mbit/s: mean |dY| {diff:.2} gray levels, {:.1} % of pixels off by > 2; \
         render+encode+decode {:.1} ms per 1080p frame (median)",
        100.0 * changed as f64 / n as f64,
        {
            let mut w = wall.clone();
            w.sort_by(f64::total_cmp);
            w[w.len() / 2]
        }
    );
    assert!(diff > 0.2, "the codec leaves visible artefacts: {diff}");
    assert!(changed > n / 200, "{changed} pixels changed");
    for (i, (f, c)) in frames.iter().enumerate() {
        let a = pad_centre(&real, f).unwrap_or_else(|| panic!("frame {i}: pad lost in H.264"));
        let b = pad_centre(&clean, c).unwrap();
        assert!(
            (a[0] - b[0]).hypot(a[1] - b[1]) < 1.0,
            "frame {i}: pad at {a:?} through H.264, {b:?} clean"
        );
    }
}

#[test]
fn h264_round_trip_cost_per_1080p_frame() {
    use alight_sim::liveview::{H264Link, H264Spec};
    let mut clean = sim(&scenario("ideal", ""));
    let mut link = H264Link::new(H264Spec {
        bitrate_bps: 4_000_000,
        refresh_frames: 30,
    })
    .unwrap();
    let mut ms = Vec::new();
    for k in 1..=10 {
        run_to(&mut clean, Duration::from_millis(100 * k));
        let f = clean.render_now().unwrap();
        let start = Instant::now();
        let out = link.round_trip(&f.data, f.width, f.height, 30.0).unwrap();
        ms.push(start.elapsed().as_secs_f64() * 1e3);
        assert!(out.is_some(), "one frame in, one frame out (frame {k})");
        assert!(link.last_encoded_bytes <= 2 * 4_000_000 / 8 / 30 + 20_000 || k == 1);
    }
    ms.sort_by(f64::total_cmp);
    eprintln!(
        "libx264 ultrafast encode + libavcodec decode: {:.1} ms per 1080p frame (median of 10)",
        ms[5]
    );
}

#[test]
fn same_seed_same_frames_with_the_full_pipeline() {
    let fly = |seed: u64| {
        let mut s = sim(&scenario("realistic", "").with_seed(seed));
        let mut out = Vec::new();
        for k in 1..=30 {
            run_to(&mut s, Duration::from_millis(100 * k));
            if let Some(f) = s.latest_frame() {
                out.push((f.captured_at, f.gimbal, f.data));
            }
        }
        out
    };
    let a = fly(4);
    let b = fly(4);
    assert!(a.len() > 20, "{} frames", a.len());
    assert_eq!(a.len(), b.len());
    assert!(a.iter().zip(&b).all(|(x, y)| x == y), "runs differ");
}
