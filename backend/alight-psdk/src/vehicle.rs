//! [`PsdkVehicle`]: `alight_vehicle::Vehicle` over the Payload SDK.
//!
//! Compiled when an SDK is linked: the real `libpayloadsdk.a` (feature `psdk` with
//! `PSDK_LIB_DIR`), the recording fake (feature `fake-psdk`), or this crate's unit tests (which
//! link the fake). The tests therefore run this very code against the fake's symbols.
//!
//! The SDK is a process-wide singleton with C callbacks that carry no user pointer: the state
//! they touch (event queue, authority flag, last telemetry arrival, video input) lives in one
//! process-wide [`Shared`], installed by [`PsdkVehicle::connect`] and removed by
//! [`PsdkVehicle::shutdown`]. Only one `PsdkVehicle` can exist at a time.
//!
//! Gimbal, zoom and live-view calls block in DJI's library (a speed rotation for its whole
//! duration, a stream switch for over a second), so they run on the payload worker
//! ([`crate::payload`]); the loop's calls only post them and return. Flight-control calls
//! (authority, joystick, landing) are quick request/acknowledge calls and stay on the caller's
//! thread, in the order the caller makes them.

use crate::config::PsdkConfig;
use crate::convert;
use crate::hal::{self, HalSettings};
use crate::payload::{PayloadSettings, PayloadSink, PayloadWorker};
use crate::sys::*;
use crate::{osal, Clock, PsdkError};
use alight_core::command::{GimbalCommand, Velocity, ZoomAction};
use alight_core::Sensor;
use alight_vehicle::{
    FlightStatus, Frame, FrameStamp, Telemetry, Vehicle, VehicleError, VehicleEvent,
};
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// How often the zoom factor is read from the camera (a round trip to the payload, so it is not
/// done on the control loop's thread).
const ZOOM_POLL_PERIOD: Duration = Duration::from_millis(100);

/// The flight-tested app waited this long after the camera manager's init before its first
/// camera request.
const CAMERA_MANAGER_SETTLE: Duration = Duration::from_millis(500);

/// After the start-up gimbal reset, how long the gimbal is given to reach its centre before
/// the heading offset (gimbal yaw minus aircraft yaw) is measured, on the loop's clock.
const GIMBAL_RESET_SETTLE: Duration = Duration::from_secs(2);

/// While the flight controller keeps waiting for a landing confirmation, it is asked for again
/// this often (so a refused confirmation is retried).
const CONFIRMATION_RETRY: Duration = Duration::from_secs(1);

/// State shared with the SDK's callback threads.
struct Shared {
    clock: Clock,
    events: Mutex<VecDeque<VehicleEvent>>,
    authority: AtomicBool,
    last_attitude_at: Mutex<Option<Duration>>,
    sensor: Mutex<Sensor>,
    #[cfg(feature = "video")]
    video: Mutex<Option<crate::video::VideoInput>>,
}

impl Shared {
    fn push(&self, event: VehicleEvent) {
        self.events
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push_back(event);
    }
}

impl PayloadSink for Shared {
    fn event(&self, event: VehicleEvent) {
        self.push(event);
    }

    fn frames_from(&self, sensor: Sensor) {
        *self.sensor.lock().unwrap_or_else(|e| e.into_inner()) = sensor;
    }
}

static SHARED: Mutex<Option<Arc<Shared>>> = Mutex::new(None);

fn shared() -> Option<Arc<Shared>> {
    SHARED.lock().unwrap_or_else(|e| e.into_inner()).clone()
}

unsafe extern "C-unwind" fn on_authority_event(
    info: T_DjiFlightControllerJoystickCtrlAuthorityEventInfo,
) -> T_DjiReturnCode {
    // SAFETY: same contract as the body; see `no_cancel` for why it wraps.
    crate::osal::no_cancel(|| unsafe { on_authority_event_body(info) })
}

unsafe fn on_authority_event_body(
    info: T_DjiFlightControllerJoystickCtrlAuthorityEventInfo,
) -> T_DjiReturnCode {
    if let (Some(s), Some(reason)) = (shared(), convert::authority_lost_reason(info)) {
        if s.authority.swap(false, Ordering::SeqCst) {
            tracing::warn!(%reason, "joystick authority lost");
            s.push(VehicleEvent::AuthorityLost { reason });
        }
    }
    DJI_ERROR_SYSTEM_MODULE_CODE_SUCCESS
}

unsafe extern "C-unwind" fn on_attitude(
    _data: *const u8,
    _size: u16,
    _timestamp: *const T_DjiDataTimestamp,
) -> T_DjiReturnCode {
    // SAFETY: same contract as the body; see `no_cancel` for why it wraps.
    crate::osal::no_cancel(|| unsafe { on_attitude_body(_data, _size, _timestamp) })
}

unsafe fn on_attitude_body(
    _data: *const u8,
    _size: u16,
    _timestamp: *const T_DjiDataTimestamp,
) -> T_DjiReturnCode {
    if let Some(s) = shared() {
        let now = (s.clock)();
        *s.last_attitude_at.lock().unwrap_or_else(|e| e.into_inner()) = Some(now);
    }
    DJI_ERROR_SYSTEM_MODULE_CODE_SUCCESS
}

unsafe extern "C-unwind" fn on_h264(
    _position: E_DjiLiveViewCameraPosition,
    buf: *const u8,
    len: u32,
) {
    // SAFETY: same contract as the body; see `no_cancel` for why it wraps.
    crate::osal::no_cancel(|| unsafe { on_h264_body(_position, buf, len) })
}

unsafe fn on_h264_body(_position: E_DjiLiveViewCameraPosition, buf: *const u8, len: u32) {
    #[cfg(feature = "video")]
    if let Some(s) = shared() {
        if buf.is_null() || len == 0 {
            return;
        }
        // SAFETY: the SDK passes `len` readable bytes, valid for the duration of the call.
        let bytes = unsafe { std::slice::from_raw_parts(buf, len as usize) };
        let sensor = *s.sensor.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(input) = s.video.lock().unwrap_or_else(|e| e.into_inner()).as_ref() {
            input.push((s.clock)(), sensor, bytes);
        }
    }
    #[cfg(not(feature = "video"))]
    let _ = (buf, len);
}

fn check(call: &'static str, code: T_DjiReturnCode) -> Result<(), PsdkError> {
    if code == DJI_ERROR_SYSTEM_MODULE_CODE_SUCCESS {
        Ok(())
    } else {
        Err(PsdkError::Sdk { call, code })
    }
}

fn rejected(what: &'static str, code: T_DjiReturnCode) -> VehicleError {
    if code == DJI_ERROR_SYSTEM_MODULE_CODE_TIMEOUT {
        VehicleError::Timeout(what)
    } else {
        VehicleError::Rejected {
            what,
            reason: format!("PSDK error 0x{code:016X}"),
        }
    }
}

pub(crate) fn vehicle_check(what: &'static str, code: T_DjiReturnCode) -> Result<(), VehicleError> {
    if code == DJI_ERROR_SYSTEM_MODULE_CODE_SUCCESS {
        Ok(())
    } else {
        Err(rejected(what, code))
    }
}

/// Reads the latest value of a subscribed topic into its struct.
fn read_topic<T: Copy + Default>(topic: E_DjiFcSubscriptionTopic) -> Result<T, T_DjiReturnCode> {
    let mut value = T::default();
    let mut timestamp = T_DjiDataTimestamp::default();
    let size = u16::try_from(std::mem::size_of::<T>()).unwrap_or(u16::MAX);
    // SAFETY: `value` is a plain-old-data topic struct of exactly `size` bytes.
    let code = unsafe {
        DjiFcSubscription_GetLatestValueOfTopic(
            topic,
            (&mut value as *mut T).cast::<u8>(),
            size,
            &mut timestamp,
        )
    };
    if code == DJI_ERROR_SYSTEM_MODULE_CODE_SUCCESS {
        Ok(value)
    } else {
        Err(code)
    }
}

/// Start-up steps whose failure is logged and flown through, as the flight-tested app did: the
/// aircraft flies, and the stream or mode can still be set later.
fn tolerate(call: &'static str, code: T_DjiReturnCode) {
    if let Err(e) = check(call, code) {
        tracing::warn!(error = %e, "start-up step failed; going on");
    }
}

/// The heading offset of the gimbal: gimbal yaw minus aircraft yaw with the gimbal centred.
#[derive(Debug, Clone, Copy, PartialEq)]
enum HeadingOffset {
    /// Measured on the first telemetry at or after this time (the start-up reset settled).
    Due(Duration),
    Known(f64),
    /// The start-up reset failed: no measurement, no correction.
    Unmeasured,
}

/// The aircraft through the DJI Payload SDK.
pub struct PsdkVehicle {
    config: PsdkConfig,
    shared: Arc<Shared>,
    #[cfg(feature = "video")]
    video: crate::video::VideoPipeline,
    /// The stream started at start-up (the payload worker knows the current one).
    sensor: Sensor,
    payload: Option<PayloadWorker>,
    heading_offset: HeadingOffset,
    landing_requested: bool,
    confirmation_asked_at: Option<Duration>,
    link_lost: bool,
    last_telemetry: Option<Telemetry>,
    zoom_factor: Arc<AtomicU32>,
    zoom_poller: Option<(Arc<AtomicBool>, JoinHandle<()>)>,
    shut_down: bool,
}

static INSTANCE: AtomicBool = AtomicBool::new(false);

impl PsdkVehicle {
    /// Starts the SDK and every module alight uses, in the order DJI's samples use: OS and HAL
    /// handlers, core init (opens the UART and network link and identifies the aircraft), FC
    /// subscription, application start, then flight controller, gimbal manager, camera manager
    /// and live view. On failure, what was started is torn down again.
    pub fn connect(config: PsdkConfig, clock: Clock) -> Result<PsdkVehicle, PsdkError> {
        if INSTANCE.swap(true, Ordering::SeqCst) {
            return Err(PsdkError::AlreadyRunning);
        }
        match Self::start(config, clock) {
            Ok(v) => Ok(v),
            Err(e) => {
                *SHARED.lock().unwrap_or_else(|e| e.into_inner()) = None;
                INSTANCE.store(false, Ordering::SeqCst);
                Err(e)
            }
        }
    }

    fn start(config: PsdkConfig, clock: Clock) -> Result<PsdkVehicle, PsdkError> {
        #[cfg(feature = "video")]
        let video = crate::video::VideoPipeline::start().map_err(PsdkError::Video)?;
        let sensor = config.camera.initial_sensor;
        let shared = Arc::new(Shared {
            clock,
            events: Mutex::new(VecDeque::new()),
            authority: AtomicBool::new(false),
            last_attitude_at: Mutex::new(None),
            sensor: Mutex::new(sensor),
            #[cfg(feature = "video")]
            video: Mutex::new(video.input()),
        });
        *SHARED.lock().unwrap_or_else(|e| e.into_inner()) = Some(Arc::clone(&shared));

        hal::install(HalSettings {
            uart: config.uart.clone(),
            network: config.network.clone(),
        });
        // The SDK keeps the pointers it is given: the tables must live for the process.
        static OSAL: std::sync::OnceLock<T_DjiOsalHandler> = std::sync::OnceLock::new();
        static UART: std::sync::OnceLock<T_DjiHalUartHandler> = std::sync::OnceLock::new();
        static NETWORK: std::sync::OnceLock<T_DjiHalNetworkHandler> = std::sync::OnceLock::new();
        let osal = OSAL.get_or_init(osal::handler);
        let uart = UART.get_or_init(hal::uart_handler);
        let network = NETWORK.get_or_init(hal::network_handler);

        let mut user_info = T_DjiUserInfo {
            appName: [0; 32],
            appId: [0; 16],
            appKey: [0; 32],
            appLicense: [0; 512],
            developerAccount: [0; 64],
            baudRate: [0; 7],
        };
        let app = &config.app;
        let filled = fill_c_string(&mut user_info.appName, &app.name)
            .and(fill_c_string(&mut user_info.appId, &app.id))
            .and(fill_c_string(&mut user_info.appKey, &app.key))
            .and(fill_c_string(&mut user_info.appLicense, &app.license))
            .and(fill_c_string(
                &mut user_info.developerAccount,
                &app.developer_account,
            ))
            .and(fill_c_string(
                &mut user_info.baudRate,
                &config.uart.baud_rate.to_string(),
            ));
        if filled.is_none() {
            return Err(PsdkError::Credentials);
        }

        // SAFETY: the handler tables are 'static; user_info outlives the call (the SDK copies).
        unsafe {
            check(
                "DjiPlatform_RegOsalHandler",
                DjiPlatform_RegOsalHandler(osal),
            )?;
            check(
                "DjiPlatform_RegHalUartHandler",
                DjiPlatform_RegHalUartHandler(uart),
            )?;
            if config.network.is_some() {
                check(
                    "DjiPlatform_RegHalNetworkHandler",
                    DjiPlatform_RegHalNetworkHandler(network),
                )?;
                // Live view over the network opens UDP sockets through this handler, which the
                // library uses without a null check.
                check(
                    "DjiPlatform_RegSocketHandler",
                    DjiPlatform_RegSocketHandler(&crate::socket::HANDLER),
                )?;
            }
            // `[usb_bulk]` is present exactly with the USB bulk link, `[network]` with the other.
            if let Some(bulk) = &config.usb_bulk {
                crate::usb_bulk::register(bulk)?;
            }
            // The SDK's own log, from its first line on.
            tolerate("DjiLogger_AddConsole", crate::sdk_log::register());
            let code = DjiCore_Init(&user_info);
            if code != DJI_ERROR_SYSTEM_MODULE_CODE_SUCCESS {
                // Release what the failed init opened (the UART), so a retry can open it.
                let _ = crate::sdk_log::unregister();
                let _ = DjiCore_DeInit();
                return Err(PsdkError::NoAircraftLink {
                    device: config.uart.device.clone(),
                    baud_rate: config.uart.baud_rate,
                    code,
                });
            }
        }

        let mut vehicle = PsdkVehicle {
            sensor,
            shared,
            #[cfg(feature = "video")]
            video,
            payload: None,
            heading_offset: HeadingOffset::Unmeasured,
            landing_requested: false,
            confirmation_asked_at: None,
            link_lost: false,
            last_telemetry: None,
            zoom_factor: Arc::new(AtomicU32::new(1f32.to_bits())),
            zoom_poller: None,
            shut_down: false,
            config,
        };
        if let Err(e) = vehicle.start_modules() {
            vehicle.shutdown_quietly();
            return Err(e);
        }
        let settings = PayloadSettings {
            mount_position: vehicle.config.camera.mount_position,
            zoom_speed: convert::zoom_speed(vehicle.config.camera.zoom_speed),
            speed_command_s: vehicle.config.camera.speed_command_s,
            relative_angle_s: vehicle.config.camera.relative_angle_s,
            on_h264: Some(on_h264),
        };
        let sink: Arc<dyn PayloadSink> = vehicle.shared.clone();
        match PayloadWorker::start(settings, vehicle.sensor, sink) {
            Ok(worker) => vehicle.payload = Some(worker),
            Err(e) => {
                vehicle.shutdown_quietly();
                return Err(PsdkError::Thread(e.to_string()));
            }
        }
        vehicle.start_zoom_poller();
        Ok(vehicle)
    }

    fn start_modules(&mut self) -> Result<(), PsdkError> {
        let pos = self.config.camera.mount_position;
        let rid = T_DjiFlightControllerRidInfo {
            latitude: self.config.remote_id.latitude_deg.to_radians(),
            longitude: self.config.remote_id.longitude_deg.to_radians(),
            altitude: self.config.remote_id.altitude_m,
        };
        // SAFETY: the SDK core is initialised (DjiCore_Init succeeded before the modules start),
        // the callbacks are 'static functions, and every other argument is by value or points
        // to a local that outlives its call.
        unsafe {
            check("DjiFcSubscription_Init", DjiFcSubscription_Init())?;
            let topics: [(E_DjiFcSubscriptionTopic, u32, DjiReceiveDataOfTopicCallback); 7] = [
                (
                    DJI_FC_SUBSCRIPTION_TOPIC_QUATERNION,
                    DJI_DATA_SUBSCRIPTION_TOPIC_50_HZ,
                    Some(on_attitude),
                ),
                (
                    DJI_FC_SUBSCRIPTION_TOPIC_VELOCITY,
                    DJI_DATA_SUBSCRIPTION_TOPIC_50_HZ,
                    None,
                ),
                (
                    DJI_FC_SUBSCRIPTION_TOPIC_GIMBAL_ANGLES,
                    DJI_DATA_SUBSCRIPTION_TOPIC_50_HZ,
                    None,
                ),
                (
                    DJI_FC_SUBSCRIPTION_TOPIC_RC,
                    DJI_DATA_SUBSCRIPTION_TOPIC_50_HZ,
                    None,
                ),
                (
                    DJI_FC_SUBSCRIPTION_TOPIC_STATUS_FLIGHT,
                    DJI_DATA_SUBSCRIPTION_TOPIC_10_HZ,
                    None,
                ),
                (
                    DJI_FC_SUBSCRIPTION_TOPIC_STATUS_DISPLAYMODE,
                    DJI_DATA_SUBSCRIPTION_TOPIC_10_HZ,
                    None,
                ),
                (
                    DJI_FC_SUBSCRIPTION_TOPIC_HEIGHT_FUSION,
                    DJI_DATA_SUBSCRIPTION_TOPIC_10_HZ,
                    None,
                ),
            ];
            for (topic, freq, cb) in topics {
                check(
                    "DjiFcSubscription_SubscribeTopic",
                    DjiFcSubscription_SubscribeTopic(topic, freq, cb),
                )?;
            }
            // DJI's samples start the subscription before telling the aircraft the payload is
            // ready, and the flight-control, gimbal, camera and live-view modules after.
            check("DjiCore_ApplicationStart", DjiCore_ApplicationStart())?;
            check("DjiFlightController_Init", DjiFlightController_Init(rid))?;
            check(
                "DjiFlightController_RegJoystickCtrlAuthorityEventCallback",
                DjiFlightController_RegJoystickCtrlAuthorityEventCallback(Some(on_authority_event)),
            )?;
            check("DjiGimbalManager_Init", DjiGimbalManager_Init())?;
            // Yaw-follow: the gimbal yaw stays fixed relative to the aircraft, as phi_g assumes.
            tolerate(
                "DjiGimbalManager_SetMode",
                DjiGimbalManager_SetMode(pos, DJI_GIMBAL_MODE_YAW_FOLLOW),
            );
            // Centred, so that the heading offset can be measured once it settles.
            let reset = DjiGimbalManager_Reset(pos, DJI_GIMBAL_RESET_MODE_PITCH_AND_YAW);
            self.heading_offset = if reset == DJI_ERROR_SYSTEM_MODULE_CODE_SUCCESS {
                HeadingOffset::Due((self.shared.clock)() + GIMBAL_RESET_SETTLE)
            } else {
                tolerate("DjiGimbalManager_Reset", reset);
                HeadingOffset::Unmeasured
            };
            check("DjiCameraManager_Init", DjiCameraManager_Init())?;
            std::thread::sleep(CAMERA_MANAGER_SETTLE);
            tolerate(
                "DjiCameraManager_SetStreamSource",
                DjiCameraManager_SetStreamSource(pos, convert::stream_source(self.sensor)),
            );
            tolerate(
                "DjiCameraManager_SetOpticalZoomParam",
                DjiCameraManager_SetOpticalZoomParam(
                    pos,
                    DJI_CAMERA_ZOOM_DIRECTION_IN,
                    self.config.camera.initial_zoom as f32,
                ),
            );
            check("DjiLiveview_Init", DjiLiveview_Init())?;
            check(
                "DjiLiveview_StartH264Stream",
                DjiLiveview_StartH264Stream(
                    pos,
                    convert::liveview_source(self.sensor),
                    Some(on_h264),
                ),
            )?;
        }
        Ok(())
    }

    fn start_zoom_poller(&mut self) {
        let stop = Arc::new(AtomicBool::new(false));
        let (stop2, factor) = (Arc::clone(&stop), Arc::clone(&self.zoom_factor));
        let pos = self.config.camera.mount_position;
        let spawned = std::thread::Builder::new()
            .name("alight-psdk-zoom".into())
            .spawn(move || {
                while !stop2.load(Ordering::SeqCst) {
                    let mut p = T_DjiCameraManagerOpticalZoomParam::default();
                    // SAFETY: valid out-pointer.
                    let code = unsafe { DjiCameraManager_GetOpticalZoomParam(pos, &mut p) };
                    if code == DJI_ERROR_SYSTEM_MODULE_CODE_SUCCESS
                        && p.currentOpticalZoomFactor.is_finite()
                        && p.currentOpticalZoomFactor > 0.0
                    {
                        factor.store(p.currentOpticalZoomFactor.to_bits(), Ordering::SeqCst);
                    }
                    std::thread::sleep(ZOOM_POLL_PERIOD);
                }
            });
        match spawned {
            Ok(handle) => self.zoom_poller = Some((stop, handle)),
            Err(e) => {
                tracing::error!(error = %e, "zoom poller did not start; telemetry zoom stays at its last value")
            }
        }
    }

    /// Brakes to a hover and releases joystick authority first (the pilot gets the aircraft
    /// back at once), then stops the payload worker, the zoom, resets the gimbal (centred,
    /// level: the pilot's normal view), stops the live view and deinitialises the SDK.
    /// Idempotent; also run by `Drop` (so on exit and on a panic that unwinds through the
    /// owner). Returns the first error; every step is attempted regardless.
    pub fn shutdown(&mut self) -> Result<(), VehicleError> {
        if self.shut_down {
            return Ok(());
        }
        self.shut_down = true;
        let pos = self.config.camera.mount_position;
        let mut first: Option<VehicleError> = None;
        let mut note = |r: Result<(), VehicleError>| {
            if let Err(e) = r {
                tracing::warn!(error = %e, "shutdown step failed");
                first.get_or_insert(e);
            }
        };
        // SAFETY: by-value arguments only; the SDK is still initialised here.
        unsafe {
            // Always released, whatever alight believes it holds: releasing authority that is
            // not held is harmless, keeping it by mistake is not.
            if self.shared.authority.swap(false, Ordering::SeqCst) {
                note(vehicle_check(
                    "hover",
                    DjiFlightController_ExecuteJoystickAction(
                        T_DjiFlightControllerJoystickCommand::default(),
                    ),
                ));
            }
            note(vehicle_check(
                "release authority",
                DjiFlightController_ReleaseJoystickCtrlAuthority(),
            ));
        }
        if let Some((stop, handle)) = self.zoom_poller.take() {
            stop.store(true, Ordering::SeqCst);
            let _ = handle.join();
        }
        let (streaming, zoom_running) = match self.payload.as_mut().map(PayloadWorker::stop) {
            Some(state) => (state.streaming, state.zoom_direction.is_some()),
            None => (self.sensor, false),
        };
        self.payload = None;
        // SAFETY: by-value arguments only; the SDK is still initialised here.
        unsafe {
            if zoom_running {
                note(vehicle_check(
                    "stop zoom",
                    DjiCameraManager_StopContinuousOpticalZoom(pos),
                ));
            }
            note(vehicle_check(
                "gimbal reset",
                DjiGimbalManager_Reset(pos, DJI_GIMBAL_RESET_MODE_PITCH_AND_YAW),
            ));
            note(vehicle_check(
                "stop live view",
                DjiLiveview_StopH264Stream(pos, convert::liveview_source(streaming)),
            ));
            let _ = DjiLiveview_Deinit();
            let _ = DjiCameraManager_DeInit();
            let _ = DjiGimbalManager_Deinit();
            let _ = DjiFlightController_DeInit();
            let _ = DjiFcSubscription_DeInit();
            let _ = crate::sdk_log::unregister();
            let _ = DjiCore_DeInit();
        }
        #[cfg(feature = "video")]
        {
            *self.shared.video.lock().unwrap_or_else(|e| e.into_inner()) = None;
            self.video.stop();
        }
        *SHARED.lock().unwrap_or_else(|e| e.into_inner()) = None;
        INSTANCE.store(false, Ordering::SeqCst);
        first.map_or(Ok(()), Err)
    }

    /// The zoom lens' factor, as last read from the camera.
    fn zoom_factor(&self) -> f64 {
        f64::from(f32::from_bits(self.zoom_factor.load(Ordering::SeqCst)))
    }

    /// The sensor whose stream runs.
    fn streaming(&self) -> Sensor {
        self.payload
            .as_ref()
            .map_or(self.sensor, |p| p.state().streaming)
    }

    /// The payload worker, for commands; `Io` once shut down.
    fn worker(&self) -> Result<&PayloadWorker, VehicleError> {
        self.payload
            .as_ref()
            .ok_or_else(|| VehicleError::Io("the PSDK vehicle is shut down".into()))
    }

    /// Batches the payload worker has carried out (tests: an idle worker does none).
    pub fn payload_batches(&self) -> u64 {
        self.payload.as_ref().map_or(0, PayloadWorker::batches)
    }

    /// Waits until the payload worker has carried out every command posted so far (tests and
    /// the bench probe; the control loop never waits on the worker).
    pub fn wait_payload_settled(&self, limit: Duration) -> bool {
        self.payload.as_ref().is_none_or(|p| p.wait_settled(limit))
    }

    fn shutdown_quietly(&mut self) {
        if let Err(e) = self.shutdown() {
            tracing::error!(error = %e, "PSDK shutdown incomplete");
        }
    }

    fn read_telemetry(&mut self) -> Result<Telemetry, VehicleError> {
        let now = (self.shared.clock)();
        let last = *self
            .shared
            .last_attitude_at
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        let fresh = last.filter(|&t| now.saturating_sub(t) <= self.config.link.telemetry_timeout);
        let Some(time) = fresh else {
            if !self.link_lost && last.is_some() {
                self.link_lost = true;
                self.shared.push(VehicleEvent::LinkLost);
            }
            return Err(VehicleError::LinkLost);
        };
        if self.link_lost {
            self.link_lost = false;
            self.shared.push(VehicleEvent::LinkRestored);
        }
        let lost = |_| VehicleError::LinkLost;
        let q: T_DjiFcSubscriptionQuaternion =
            read_topic(DJI_FC_SUBSCRIPTION_TOPIC_QUATERNION).map_err(lost)?;
        let velocity: T_DjiFcSubscriptionVelocity =
            read_topic(DJI_FC_SUBSCRIPTION_TOPIC_VELOCITY).map_err(lost)?;
        let gimbal: T_DjiFcSubscriptionGimbalAngles =
            read_topic(DJI_FC_SUBSCRIPTION_TOPIC_GIMBAL_ANGLES).map_err(lost)?;
        let rc: T_DjiFcSubscriptionRC = read_topic(DJI_FC_SUBSCRIPTION_TOPIC_RC).map_err(lost)?;
        let status: T_DjiFcSubscriptionFlightStatus =
            read_topic(DJI_FC_SUBSCRIPTION_TOPIC_STATUS_FLIGHT).map_err(lost)?;
        let display: T_DjiFcSubscriptionDisplaymode =
            read_topic(DJI_FC_SUBSCRIPTION_TOPIC_STATUS_DISPLAYMODE).map_err(lost)?;
        let height: T_DjiFcSubscriptionHeightFusion =
            read_topic(DJI_FC_SUBSCRIPTION_TOPIC_HEIGHT_FUSION).map_err(lost)?;

        // Read once, so that sensor and zoom belong to the same state of a switch.
        let streaming = self.streaming();
        let mut t = Telemetry {
            time,
            attitude_wxyz: convert::attitude_wxyz(q),
            gimbal: alight_core::GimbalAngles::DOWN,
            flight_status: convert::flight_status(status),
            velocity_ned_mps: convert::velocity_ned(velocity),
            sticks: convert::sticks(rc),
            sensor: streaming,
            zoom: match streaming {
                Sensor::Zoom => self.zoom_factor(),
                Sensor::Wide | Sensor::Ir => 1.0,
            },
            authority: self.shared.authority.load(Ordering::SeqCst),
        };
        let heading = t.heading_deg();
        if let HeadingOffset::Due(at) = self.heading_offset {
            if time >= at {
                let offset = convert::gimbal_angles(gimbal, heading).phi_g_deg;
                tracing::info!(
                    offset_deg = offset,
                    "gimbal heading offset measured (gimbal yaw minus aircraft yaw, centred)"
                );
                self.heading_offset = HeadingOffset::Known(offset);
            }
        }
        let offset = match self.heading_offset {
            HeadingOffset::Known(o) => o,
            HeadingOffset::Due(_) | HeadingOffset::Unmeasured => 0.0,
        };
        t.gimbal = convert::gimbal_angles(gimbal, heading + offset);

        // DJI's landing protection pauses about 0.7 m above the ground and waits for a
        // confirmation; DJI's sample confirms while the fused height is in the configured
        // window (0.65 to 0.75 m). Asked again while it keeps waiting, so a refusal is retried.
        let link = &self.config.link;
        let waiting = self.landing_requested
            && t.flight_status == FlightStatus::InAir
            && matches!(
                display,
                DJI_FC_SUBSCRIPTION_DISPLAY_MODE_AUTO_LANDING
                    | DJI_FC_SUBSCRIPTION_DISPLAY_MODE_FORCE_AUTO_LANDING
            )
            && (link.landing_confirm_min_m..=link.landing_confirm_max_m)
                .contains(&f64::from(height));
        let due = self
            .confirmation_asked_at
            .is_none_or(|at| time.saturating_sub(at) >= CONFIRMATION_RETRY);
        if waiting && due {
            self.confirmation_asked_at = Some(time);
            self.shared.push(VehicleEvent::LandingConfirmationNeeded);
        }
        self.last_telemetry = Some(t.clone());
        Ok(t)
    }
}

impl Drop for PsdkVehicle {
    fn drop(&mut self) {
        self.shutdown_quietly();
    }
}

/// The aircraft keeps its own time: its telemetry is stamped by the clock given to `connect`.
impl alight_vehicle::VehicleClock for PsdkVehicle {
    fn advance(&mut self, _dt: Duration) {}
}

impl Vehicle for PsdkVehicle {
    fn telemetry(&mut self) -> Result<Telemetry, VehicleError> {
        // Called every tick: the loop is alive, so a gimbal speed rotation may go on.
        if let Some(p) = &self.payload {
            p.alive();
        }
        self.read_telemetry()
    }

    fn latest_frame(&mut self) -> Option<Frame> {
        #[cfg(feature = "video")]
        {
            let f = self.video.latest()?;
            // Gimbal and zoom at capture come from the newest telemetry (20 Hz, so at most one
            // tick apart); with no telemetry yet the frame cannot be placed and is dropped.
            let t = self.last_telemetry.as_ref()?;
            // The zoom lens' factor, whatever the telemetry's sensor said (the first frames of
            // a switch to zoom arrive before the switch is confirmed).
            let zoom = if f.sensor == Sensor::Zoom {
                self.zoom_factor()
            } else {
                1.0
            };
            Some(Frame {
                captured_at: f.captured_at,
                stamp: FrameStamp::Arrival,
                sensor: f.sensor,
                zoom,
                gimbal: t.gimbal,
                width: f.width,
                height: f.height,
                stride: f.stride,
                format: f.format,
                data: f.data,
            })
        }
        #[cfg(not(feature = "video"))]
        None
    }

    fn poll_event(&mut self) -> Option<VehicleEvent> {
        self.shared
            .events
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .pop_front()
    }

    fn obtain_authority(&mut self) -> Result<(), VehicleError> {
        // Held from before the call, so that a loss the flight controller reports while the
        // call returns is not swallowed; taken back if the call fails.
        self.shared.authority.store(true, Ordering::SeqCst);
        // SAFETY: no arguments / a by-value mode; the SDK is initialised while the vehicle
        // exists.
        let obtained = vehicle_check("joystick authority", unsafe {
            DjiFlightController_ObtainJoystickCtrlAuthority()
        });
        if let Err(e) = obtained {
            self.shared.authority.store(false, Ordering::SeqCst);
            return Err(e);
        }
        // SAFETY: as above.
        unsafe { DjiFlightController_SetJoystickMode(convert::JOYSTICK_MODE) };
        Ok(())
    }

    fn release_authority(&mut self) -> Result<(), VehicleError> {
        let held = self.shared.authority.swap(false, Ordering::SeqCst);
        // SAFETY: by-value arguments (a zeroed joystick command) into the initialised SDK, from
        // the loop's thread, the only caller of the flight controller's joystick functions.
        unsafe {
            if held {
                // Brake to a hover before handing back.
                let _ = DjiFlightController_ExecuteJoystickAction(
                    T_DjiFlightControllerJoystickCommand::default(),
                );
            }
            vehicle_check(
                "release authority",
                DjiFlightController_ReleaseJoystickCtrlAuthority(),
            )
        }
    }

    fn send_velocity(&mut self, velocity: Velocity) -> Result<(), VehicleError> {
        if !self.shared.authority.load(Ordering::SeqCst) {
            return Err(VehicleError::NoAuthority);
        }
        let (command, result) = match convert::joystick_command(velocity) {
            Some(c) => (c, Ok(())),
            None => (
                T_DjiFlightControllerJoystickCommand::default(),
                Err(VehicleError::Rejected {
                    what: "velocity",
                    reason: format!("not finite: {velocity:?}; hovering instead"),
                }),
            ),
        };
        // SAFETY: `command` goes by value (finite, or the zero command); the SDK is initialised
        // and the loop's thread is the joystick's only caller.
        vehicle_check("velocity", unsafe {
            DjiFlightController_ExecuteJoystickAction(command)
        })?;
        result
    }

    fn gimbal(&mut self, command: GimbalCommand) -> Result<(), VehicleError> {
        let cam = &self.config.camera;
        if convert::gimbal_call(command, cam.speed_command_s, cam.relative_angle_s).is_none() {
            return Err(VehicleError::Rejected {
                what: "gimbal",
                reason: format!("not finite: {command:?}"),
            });
        }
        if let HeadingOffset::Due(_) = self.heading_offset {
            // The gimbal moves before the start-up reset settled: a measurement now would take
            // the move for an offset.
            tracing::warn!(
                "gimbal commanded before the heading offset was measured; flying without it"
            );
            self.heading_offset = HeadingOffset::Unmeasured;
        }
        self.worker()?.gimbal(command);
        Ok(())
    }

    fn set_stream(&mut self, sensor: Sensor) -> Result<(), VehicleError> {
        self.worker()?.stream(sensor);
        Ok(())
    }

    fn zoom(&mut self, action: ZoomAction) -> Result<(), VehicleError> {
        if let Some(call) = convert::zoom_call(action) {
            self.worker()?.zoom(call);
        }
        Ok(())
    }

    fn start_landing(&mut self) -> Result<(), VehicleError> {
        // SAFETY: no arguments; the SDK is initialised while the vehicle exists.
        vehicle_check("landing", unsafe { DjiFlightController_StartLanding() })?;
        self.landing_requested = true;
        self.confirmation_asked_at = None;
        Ok(())
    }

    fn confirm_landing(&mut self) -> Result<(), VehicleError> {
        // SAFETY: no arguments; the SDK is initialised while the vehicle exists.
        vehicle_check("landing confirmation", unsafe {
            DjiFlightController_StartConfirmLanding()
        })
    }

    fn cancel_landing(&mut self) -> Result<(), VehicleError> {
        // SAFETY: no arguments; the SDK is initialised while the vehicle exists.
        vehicle_check("cancel landing", unsafe {
            DjiFlightController_CancelLanding()
        })?;
        self.landing_requested = false;
        self.confirmation_asked_at = None;
        Ok(())
    }
}
