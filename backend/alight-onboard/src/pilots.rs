//! The landing loop ([`LoopPilot`]) over each concrete vehicle: the simulator, the DJI Payload
//! SDK and a MAVLink autopilot, each built from the validated configuration.

use alight_config::Config;
use alight_core::PadLayout;
use alight_service::flight::LoopPilot;
use alight_service::ServiceError;
use alight_sim::{Hardware, Scenario, Sim};
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

/// The simulated world of `scenario` (after `prepare`, e.g. the stream the scenario starts on),
/// its camera and gimbal those of the configuration's camera file, and the scenario's pad
/// (the pad that is in the world) as the configuration lays it out.
pub(crate) fn simulator(
    config: &Config,
    scenario: &Scenario,
) -> Result<(Sim, PadLayout), ServiceError> {
    let pad = config
        .pads
        .get(&scenario.pad.id)
        .cloned()
        .ok_or_else(|| ServiceError::unknown_pad(&scenario.pad.id, config.pads.keys()))?;
    let sim = Sim::new(scenario, hardware(config), pad.clone())
        .map_err(|e| ServiceError::setup("the simulator", e))?;
    Ok((sim, pad))
}

/// The simulated camera and gimbal: those of the configuration's camera file.
pub(crate) fn hardware(config: &Config) -> Hardware {
    Hardware::from_camera_file(&alight_config::camera::CameraFile {
        rig: config.camera.clone(),
        timing: config.camera_timing,
        gimbal: config.gimbal,
    })
}

/// The simulated drone flying `scenario`, with the loop following the scenario's pad and every
/// configured pad selectable.
pub fn sim_pilot(config: &Config, scenario: &Scenario) -> Result<LoopPilot<Sim>, ServiceError> {
    let (sim, pad) = simulator(config, scenario)?;
    LoopPilot::from_config(sim, config, pad)
}

/// The landing loop over the real aircraft: connect through the DJI Payload SDK with the
/// settings in `psdk_file`, stamping telemetry and frames with the loop's clock (`epoch`).
pub fn psdk_pilot(
    config: &Config,
    psdk_file: &Path,
    epoch: Instant,
) -> Result<LoopPilot<alight_psdk::PsdkVehicle>, ServiceError> {
    use alight_psdk::PsdkError;
    // Refuse before reading the SDK settings or opening the UART when this build cannot fly.
    if !cfg!(feature = "psdk") {
        return Err(ServiceError::VehicleNotInBuild(
            PsdkError::NotBuilt.to_string(),
        ));
    }
    let pad = selected_pad(config)?;
    let psdk = alight_psdk::config::load(psdk_file)
        .map_err(|e| ServiceError::setup("the Payload SDK settings", e))?;
    let clock: alight_psdk::Clock = Arc::new(move || epoch.elapsed());
    let vehicle = alight_psdk::connect(psdk, clock).map_err(|e| match e {
        PsdkError::NotBuilt | PsdkError::NotLinked => {
            ServiceError::VehicleNotInBuild(e.to_string())
        }
        other => ServiceError::setup("the Payload SDK", other),
    })?;
    LoopPilot::from_config(vehicle, config, pad)
}

/// The MAVLink autopilot's pilot: `mavlink.toml` read, the link open, the first heartbeat in.
pub fn mavlink_pilot(
    config: &Config,
    mavlink_file: &Path,
    epoch: Instant,
) -> Result<LoopPilot<alight_mavlink::MavlinkVehicle>, ServiceError> {
    let pad = selected_pad(config)?;
    let settings = alight_mavlink::config::load(mavlink_file)
        .map_err(|e| ServiceError::setup("the MAVLink settings", e))?;
    let clock: alight_mavlink::Clock = Arc::new(move || epoch.elapsed());
    let vehicle = alight_mavlink::MavlinkVehicle::connect(settings, clock)
        .map_err(|e| ServiceError::setup("the MAVLink link", e))?;
    LoopPilot::from_config(vehicle, config, pad)
}

/// The pad a real aircraft's loop follows first: the configuration's selected pad.
fn selected_pad(config: &Config) -> Result<PadLayout, ServiceError> {
    config
        .selected()
        .cloned()
        .ok_or_else(|| ServiceError::unknown_pad(&config.selected_pad, config.pads.keys()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use alight_service::{OperatorActions, Pilot};
    use std::path::PathBuf;
    use std::time::Duration;

    #[test]
    fn a_scenario_pad_missing_from_the_configuration_is_a_typed_error_naming_the_pads() {
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
        let config = Config::load(&root.join("config/alight.toml")).expect("configuration");
        let mut scenario =
            Scenario::load(&root.join("config/scenarios/active-ir-15m.toml")).expect("scenario");
        scenario.pad.id = "heliport".into();
        match sim_pilot(&config, &scenario) {
            Err(ServiceError::UnknownPad { id, known }) => {
                assert_eq!(id, "heliport");
                assert_eq!(known, "active-ir, passive-ir, visual");
            }
            Err(other) => panic!("another error: {other}"),
            Ok(_) => panic!("a pilot for a pad that is not configured"),
        }
    }

    /// The real pilot over the simulator: the arrival stamped by the detection worker reaches
    /// the output of the tick that sends the first command computed from that frame.
    #[test]
    fn the_simulated_pilot_reports_frame_to_command_once_flying_on_detections() {
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
        let config = Config::load(&root.join("config/alight.toml")).expect("configuration");
        let scenario =
            Scenario::load(&root.join("config/scenarios/active-ir-15m.toml")).expect("scenario");
        let mut pilot = sim_pilot(&config, &scenario).expect("pilot");
        let period = config.service.control_period();
        let started = Instant::now();
        let mut now = Duration::ZERO;
        let first = pilot.tick(now, OperatorActions::default());
        assert_eq!(first.frame_to_command, None, "not armed");
        let arm = OperatorActions {
            arm: true,
            ..OperatorActions::default()
        };
        let mut operator = arm;
        // Bounded by ticks of wall time (a slow machine only takes longer), never by speed.
        for _ in 0..2400 {
            std::thread::sleep(period);
            now += period;
            let out = pilot.tick(now, std::mem::take(&mut operator));
            if let Some(latency) = out.frame_to_command {
                assert!(out.record.armed);
                assert!(out.record.detection.is_some(), "{:?}", out.record);
                assert!(latency > Duration::ZERO && latency <= started.elapsed());
                return;
            }
        }
        panic!("no command computed from a detection in 2400 ticks");
    }
}
