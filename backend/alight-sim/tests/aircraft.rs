//! The aircraft's own imperfections through the `Vehicle` trait: gimbal reports, attitude and
//! stabilisation, the flight controller's landing drift (`[gimbal]`, `[landing]`).

use alight_core::geometry::{direction_deg, offset_angles};
use alight_core::{DetectorSettings, PadLayout, Velocity};
use alight_sim::{Hardware, Scenario, Sim};
use alight_vehicle::Vehicle;
use alight_vision::Detector;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn pads() -> BTreeMap<String, PadLayout> {
    let dir = repo().join("config/pads");
    alight_config::pad::load_pads_dir(&dir, &dir, "pads_dir").unwrap()
}

const DT: Duration = Duration::from_millis(50);

fn scenario(extra: &str, start: &str) -> Scenario {
    let text = format!(
        "name = \"t\"\nseed = 5\ntime_limit_s = 120\n[start]\n{start}\n[pad]\nid = \"visual\"\nside_m = 1.0\n[camera]\nsensor = \"wide\"\n{extra}\n"
    );
    Scenario::parse(&text, Path::new("test.toml")).unwrap()
}

fn sim(s: &Scenario) -> Sim {
    let layout = pads()[&s.pad.id].clone();
    Sim::new(s, Hardware::h20t(), layout).unwrap()
}

/// The pad's direction as alight would compute it from a frame, and the truth.
fn measured_and_true(sim: &mut Sim) -> ((f64, f64), (f64, f64)) {
    let mut det = Detector::new(sim.layout(), &DetectorSettings::default()).unwrap();
    for _ in 0..100 {
        if let Some(frame) = sim.latest_frame() {
            let pad = det.detect(&frame).unwrap().pad.expect("pad detected");
            let model = sim.hardware().rig.sensor(frame.sensor).clone();
            let o = offset_angles(&model, frame.zoom, pad.center_px[0], pad.center_px[1]);
            let t = sim.truth();
            return (direction_deg(frame.gimbal, o), (t.phi_deg, t.theta_deg));
        }
        sim.advance(Duration::from_millis(10));
    }
    panic!("no frame");
}

#[test]
fn gimbal_report_bias_and_heading_offset_shift_the_measured_direction_by_as_much() {
    // The pad 8 m north, 10 m below, the camera looking at it (theta 38.7 deg).
    let start = "distance_m = 8\naltitude_m = 10\nbearing_deg = 0\nheading_deg = 0\ngimbal_pitch_deg = -51.3";
    let (exact, truth) = measured_and_true(&mut sim(&scenario("", start)));
    assert!(
        (exact.0 - truth.0).abs() < 0.2 && (exact.1 - truth.1).abs() < 0.2,
        "{exact:?} {truth:?}"
    );
    let extra = "[gimbal]\npitch_bias_deg = 1.5\nheading_offset_deg = 4.0";
    let (biased, truth) = measured_and_true(&mut sim(&scenario(extra, start)));
    // theta_g = 90 + pitch: a pitch reported 1.5 deg high reads theta 1.5 deg larger; the yaw
    // reads 4 deg clockwise of the truth.
    assert!(
        (biased.1 - truth.1 - 1.5).abs() < 0.25,
        "{biased:?} {truth:?}"
    );
    assert!(
        (biased.0 - truth.0 - 4.0).abs() < 0.4,
        "{biased:?} {truth:?}"
    );
    // Telemetry carries the same report.
    let mut s = sim(&scenario(extra, start));
    let t = s.telemetry().unwrap();
    assert!(
        (t.gimbal.dji_pitch_deg() - (-51.3 + 1.5)).abs() < 1e-9,
        "{t:?}"
    );
}

#[test]
fn accelerating_tilts_the_airframe_and_a_lagging_gimbal_tilts_the_camera_briefly() {
    let start = "distance_m = 0\naltitude_m = 30\nbearing_deg = 0\nheading_deg = 90";
    let extra = "[gimbal]\nstabilisation_lag_s = 0.04";
    let mut s = sim(&scenario(extra, start));
    s.obtain_authority().unwrap();
    let mut worst_pitch: f64 = 0.0;
    let mut worst_camera: f64 = 0.0;
    let mut last_v = s.telemetry().unwrap().velocity_ned_mps;
    for _ in 0..40 {
        s.send_velocity(Velocity {
            forward_mps: 3.0,
            ..Velocity::ZERO
        })
        .unwrap();
        s.advance(DT);
        let t = s.telemetry().unwrap();
        // Heading east: forward acceleration is the east component's change.
        let accel = (t.velocity_ned_mps[1] - last_v[1]) / DT.as_secs_f64();
        last_v = t.velocity_ned_mps;
        let truth = s.truth();
        let want = (-(accel / 9.81).atan().to_degrees()).max(-30.0);
        // Drag leans it further into its motion (up to the 30 deg limit).
        assert!(truth.pitch_deg <= want + 1e-9, "{} {want}", truth.pitch_deg);
        assert!((t.heading_deg() - 90.0).abs() < 1e-6, "{}", t.heading_deg());
        worst_pitch = worst_pitch.min(truth.pitch_deg);
        worst_camera = worst_camera.max(truth.camera_tilt_deg[1].abs());
    }
    // A 3 m/s step through a 0.4 s lag starts at 7.5 m/s²: 37 deg, limited to 30.
    assert!((worst_pitch + 30.0).abs() < 1e-6, "{worst_pitch}");
    assert!(worst_camera > 0.5, "{worst_camera}");
    // In steady flight the camera is level again and only drag tilts the airframe.
    let truth = s.truth();
    assert!(
        truth.camera_tilt_deg[1].abs() < 0.05,
        "{:?}",
        truth.camera_tilt_deg
    );
    assert!(
        truth.pitch_deg < -0.5 && truth.pitch_deg > -2.0,
        "{}",
        truth.pitch_deg
    );
}

/// Where the flight controller's landing from 5 m puts the aircraft, per seed.
fn fc_landing_offset(extra: &str, seed: u64) -> f64 {
    let start = "distance_m = 0\naltitude_m = 5\nbearing_deg = 0\nheading_deg = 0";
    let mut s = sim(&scenario(extra, start).with_seed(seed));
    s.obtain_authority().unwrap();
    s.start_landing().unwrap();
    for _ in 0..400 {
        s.advance(DT);
        while let Some(e) = s.poll_event() {
            if e == alight_vehicle::VehicleEvent::LandingConfirmationNeeded {
                s.confirm_landing().unwrap();
            }
        }
        if let Some(td) = s.touchdown() {
            // The pad is at the start point: the error is the drift.
            return td.error_m;
        }
    }
    panic!("no touchdown");
}

#[test]
fn the_flight_controllers_landing_drifts_as_much_as_its_parameters_say() {
    assert_eq!(fc_landing_offset("", 1), 0.0, "ideal, no wind: no drift");
    let extra =
        "[landing]\ndrift_speed_mps = 0.05\ndrift_correlation_s = 2\nground_effect_height_m = 0";
    let offsets: Vec<f64> = (0..12).map(|seed| fc_landing_offset(extra, seed)).collect();
    assert_eq!(
        offsets[3],
        fc_landing_offset(extra, 3),
        "deterministic per seed"
    );
    // About 7.4 s of drift from rest (to 0.5 m in 6.4 s, the confirmation, 0.7 s more): the
    // integral of an OU velocity started at 0 has a variance of 2 s² tau (T - tau (1 -
    // e^-(T/tau))) - s² tau² (1 - e^-(T/tau))² per axis; the horizontal RMS is sqrt(2) times.
    let (sigma, tau, t) = (0.05f64, 2.0f64, 7.4f64);
    let e = 1.0 - (-t / tau).exp();
    let per_axis = 2.0 * sigma * sigma * tau * (t - tau * e) - (sigma * tau * e).powi(2);
    let want = (2.0 * per_axis).sqrt();
    let rms = (offsets.iter().map(|x| x * x).sum::<f64>() / offsets.len() as f64).sqrt();
    assert!(
        rms > 0.5 * want && rms < 1.6 * want,
        "{rms} {want} {offsets:?}"
    );
}

#[test]
fn gusts_lean_a_hovering_airframe_a_little_and_barely_tilt_the_camera() {
    // Hovering in 3 m/s of wind with 1.5 m/s gusts: the airframe leans into the air's drag
    // (2 deg at 3 m/s) and the gusts move that slowly; the gimbal's lag leaves the camera a
    // fraction of a degree (a tilt that jumped with each gust step would blur every frame).
    let start = "distance_m = 0\naltitude_m = 30\nbearing_deg = 0\nheading_deg = 0";
    let extra = "[gimbal]\nstabilisation_lag_s = 0.04\n[wind]\nmean_mps = 3\ngust_max_mps = 1.5\ndirection_deg = 90";
    let mut s = sim(&scenario(extra, start));
    s.obtain_authority().unwrap();
    let (mut lean, mut camera, mut step): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let mut last = s.truth();
    for _ in 0..400 {
        s.send_velocity(Velocity::ZERO).unwrap();
        s.advance(DT);
        let t = s.truth();
        lean = lean.max(t.roll_deg.abs()).max(t.pitch_deg.abs());
        camera = camera
            .max(t.camera_tilt_deg[0].abs())
            .max(t.camera_tilt_deg[1].abs());
        step = step
            .max((t.roll_deg - last.roll_deg).abs())
            .max((t.pitch_deg - last.pitch_deg).abs());
        last = t;
    }
    assert!(lean > 0.5 && lean < 6.0, "lean {lean}");
    assert!(step < 0.5, "tilt step per 50 ms {step}");
    assert!(camera < 0.2, "camera tilt {camera}");
}

#[test]
fn a_gimbal_told_to_point_down_centres_on_its_own_readings_not_on_the_truth() {
    // The gimbal starts 30 deg off nadir and yawed; its readings are off the truth by 0.3 deg
    // of pitch and a heading offset of 0.8 deg growing 0.3 deg a minute.
    let gimbal = "[gimbal]\npitch_bias_deg = 0.3\nheading_offset_deg = 0.8\nheading_drift_deg_per_min = 0.3\nnoise_deg = 0\nreport_deadband_deg = 0.1";
    let start = "distance_m = 0\naltitude_m = 20\nbearing_deg = 0\nheading_deg = 0\ngimbal_pitch_deg = -60\ngimbal_yaw_deg = 12";
    let mut s = sim(&scenario(gimbal, start));
    // At 60 s the heading offset is 1.1 deg.
    while s.now() < Duration::from_secs(60) {
        s.advance(DT);
    }
    s.gimbal(alight_core::GimbalCommand::Down).unwrap();
    for _ in 0..100 {
        s.telemetry().unwrap();
        s.advance(DT);
    }
    let t = s.truth();
    let reported = s.telemetry().unwrap().gimbal;
    // What the gimbal reads: down and centred, within the report deadband.
    assert!(
        reported.theta_g_deg.abs() < 0.1 && reported.phi_g_deg.abs() < 0.1,
        "reported {reported:?}"
    );
    // Where it truly points: off by the readings' offset at the time of the command.
    assert!(
        (t.gimbal.theta_g_deg + 0.3).abs() < 0.02,
        "true pitch past nadir by the bias: {:?}",
        t.gimbal
    );
    assert!(
        (t.gimbal.phi_g_deg + 1.1).abs() < 0.02,
        "true yaw off centre by the heading offset: {:?}",
        t.gimbal
    );
}
