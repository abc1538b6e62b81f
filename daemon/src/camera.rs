//! The camera thread: renders the simulated camera's frames and publishes them
//! zero-copy on `<prefix>/camera`.
//!
//! The loop thread decides *when* a frame is taken (every
//! `rate_hz / camera.rate_hz` cycles, from the arm as measured in that cycle)
//! and hands a [`Shutter`] to this thread through the bridge; rendering (a few
//! milliseconds at 800x600) never runs on the loop thread. Frames are rendered
//! straight into the loaned shared-memory sample. Noise is seeded by the cycle,
//! so a frame is the same whenever it is rendered. With nobody subscribed,
//! nothing is rendered.
//!
//! Like the journal, `<prefix>/camera` does not overflow: under the virtual
//! clock a subscriber that has not taken its frames holds the camera (and, once
//! [`crate::bridge::SHUTTER_CAPACITY`] exposures wait, the loop) back; under
//! the real-time clock it loses frames, which shows as a gap in frame numbers.

use std::sync::mpsc::Sender;
use std::time::{Duration, Instant};

use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe;
use mimic_shm_types::camera::{FrameFormat, FrameHeader, PointStatus};
use mimic_shm_types::{Header, services};
use mimic_sim::{CameraConfig, CameraMode, Renderer, Scene, SceneConfig, Visibility};

use crate::bridge::{Bridge, Shutter};
use crate::ipc_setup::{IpcError, JournalPolicy};
use mimic_client::contract::{
    CAMERA_BUFFER, CAMERA_NODE_NAME, CAMERA_SUBSCRIBERS, node_name, service_name,
};
/// Sleep of the camera thread when no exposure is waiting.
const IDLE_SLEEP: Duration = Duration::from_micros(500);
/// Sleep of the camera thread when no exposure is waiting while exposures
/// come fast (the last two within [`BUSY_WINDOW`] of each other and of now),
/// under the virtual clock: there a busy loop runs a cycle in a few
/// microseconds, so a frame is due every 0.1–0.2 ms of wall time, and the loop
/// stops once [`crate::bridge::SHUTTER_CAPACITY`] exposures wait; a 0.5 ms
/// sleep would hold it back. An idle daemon (one exposure per 40 ms of wall
/// time) keeps the slow sleep.
const BUSY_SLEEP: Duration = Duration::from_micros(20);
/// Exposures this close together (wall time) make the camera poll fast.
const BUSY_WINDOW: Duration = Duration::from_millis(2);

/// What the camera thread did, for the exit log line.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CameraReport {
    /// Frames published.
    pub published: u64,
    /// Exposures skipped because nobody subscribed.
    pub unobserved: u64,
    /// Frames that failed to loan or send.
    pub errors: u64,
}

type FramePublisher = Publisher<ipc::Service, [u8], FrameHeader>;

fn point_status(v: Visibility) -> PointStatus {
    match v {
        Visibility::Visible => PointStatus::Visible,
        Visibility::BehindCamera => PointStatus::BehindCamera,
        Visibility::OutOfView => PointStatus::OutOfView,
        Visibility::Occluded => PointStatus::Occluded,
    }
}

/// The camera thread's body: serves exposures until the loop finishes.
pub fn camera_thread(
    prefix: &str,
    camera: &CameraConfig,
    scene_config: &SceneConfig,
    policy: JournalPolicy,
    bridge: &Bridge,
    ready: Sender<Result<(), IpcError>>,
) -> CameraReport {
    let opened = open(prefix, camera, policy);
    let (service, publisher, _node) = match opened {
        Ok(ports) => {
            let _ = ready.send(Ok(()));
            ports
        }
        Err(e) => {
            let _ = ready.send(Err(e));
            return CameraReport::default();
        }
    };
    let mut renderer = match Renderer::new(camera) {
        Ok(r) => Some(r),
        Err(e) => {
            // Validated with the configuration; keep serving point frames.
            tracing::error!("camera renderer unavailable: {e}");
            None
        }
    };
    let geometry = mimic_sim::Camera::new(camera).ok();
    let mut report = CameraReport::default();
    let mut scene: Option<(u64, Scene)> = None;
    let lockstep = policy.hold.is_some();
    // Wall time of the last exposure, and whether it followed the one before
    // within BUSY_WINDOW.
    let mut last_exposure: Option<(Instant, bool)> = None;
    loop {
        let Some(shutter) = bridge.take_shutter() else {
            if bridge.is_finished() {
                break;
            }
            let busy = lockstep
                && last_exposure.is_some_and(|(t, fast)| fast && t.elapsed() < BUSY_WINDOW);
            std::thread::sleep(if busy { BUSY_SLEEP } else { IDLE_SLEEP });
            continue;
        };
        if lockstep {
            let now = Instant::now();
            let fast = last_exposure.is_some_and(|(t, _)| now.duration_since(t) < BUSY_WINDOW);
            last_exposure = Some((now, fast));
        }
        if service.dynamic_config().number_of_subscribers() == 0 {
            report.unobserved += 1;
            continue;
        }
        if scene
            .as_ref()
            .is_none_or(|(rev, _)| *rev != shutter.scene.revision)
        {
            scene = mimic_sim::scene_from_sample(scene_config, &shutter.scene)
                .map(|s| (shutter.scene.revision, s));
        }
        let Some((_, current)) = scene.as_ref() else {
            report.errors += 1;
            continue;
        };
        let sent = match (camera.mode, renderer.as_mut()) {
            (CameraMode::Render, Some(renderer)) => {
                publish_image(&publisher, renderer, current, &shutter)
            }
            _ => publish_point(&publisher, geometry.as_ref(), camera, current, &shutter),
        };
        match sent {
            Ok(()) => report.published += 1,
            Err(()) => report.errors += 1,
        }
    }
    report
}

fn header(camera: &CameraConfig, shutter: &Shutter, format: FrameFormat) -> FrameHeader {
    FrameHeader {
        header: Header::CURRENT,
        format: format.code(),
        point_status: PointStatus::None.code(),
        width: camera.width,
        height: camera.height,
        stride: match format {
            FrameFormat::Rgb8 => camera.width * 3,
            FrameFormat::Point => 0,
        },
        reserved: 0,
        frame: shutter.frame,
        cycle: shutter.cycle,
        time_s: shutter.time_s,
        scene_revision: shutter.scene.revision,
        point_u: f64::NAN,
        point_v: f64::NAN,
    }
}

fn publish_image(
    publisher: &FramePublisher,
    renderer: &mut Renderer,
    scene: &Scene,
    shutter: &Shutter,
) -> Result<(), ()> {
    let camera = *renderer.camera().config();
    let mut sample = publisher.loan_slice(renderer.frame_len()).map_err(|_| ())?;
    *sample.user_header_mut() = header(&camera, shutter, FrameFormat::Rgb8);
    let marker = scene.marker_centre(shutter.flange);
    renderer
        .render(scene, marker, shutter.cycle, sample.payload_mut())
        .map_err(|_| ())?;
    match sample.send() {
        Ok(_) | Err(iceoryx2::port::SendError::UnableToDeliver) => Ok(()),
        Err(_) => Err(()),
    }
}

fn publish_point(
    publisher: &FramePublisher,
    geometry: Option<&mimic_sim::Camera>,
    camera: &CameraConfig,
    scene: &Scene,
    shutter: &Shutter,
) -> Result<(), ()> {
    let geometry = geometry.ok_or(())?;
    let point = geometry.observe_marker(scene, scene.marker_centre(shutter.flange), shutter.cycle);
    let sample = publisher.loan_slice(0).map_err(|_| ())?;
    let mut sample = sample;
    let h = sample.user_header_mut();
    *h = header(camera, shutter, FrameFormat::Point);
    h.point_status = point_status(point.why).code();
    h.point_u = point.u;
    h.point_v = point.v;
    match sample.send() {
        Ok(_) | Err(iceoryx2::port::SendError::UnableToDeliver) => Ok(()),
        Err(_) => Err(()),
    }
}

/// The service of `<prefix>/camera` (opened or created). The IPC thread
/// creates it together with the command service, so that a client that can
/// connect can also subscribe to the camera; the camera thread opens it again
/// for its publisher.
pub(crate) type CameraService = publish_subscribe::PortFactory<ipc::Service, [u8], FrameHeader>;

/// Opens or creates `<prefix>/camera` with the daemon's settings.
pub(crate) fn camera_service(
    node: &Node<ipc::Service>,
    prefix: &str,
) -> Result<CameraService, IpcError> {
    let (text, name) =
        service_name(prefix, services::CAMERA).map_err(|cause| IpcError::Service {
            service: services::name(prefix, services::CAMERA),
            cause,
        })?;
    node.service_builder(&name)
        .publish_subscribe::<[u8]>()
        .user_header::<FrameHeader>()
        .max_publishers(1)
        .max_subscribers(CAMERA_SUBSCRIBERS)
        .subscriber_max_buffer_size(CAMERA_BUFFER)
        .subscriber_max_borrowed_samples(2)
        .history_size(0)
        .enable_safe_overflow(false)
        .open_or_create()
        .map_err(|e| IpcError::Incompatible {
            service: text,
            prefix: prefix.to_owned(),
            cause: format!("{e:?}"),
        })
}

type CameraPorts = (
    publish_subscribe::PortFactory<ipc::Service, [u8], FrameHeader>,
    FramePublisher,
    Node<ipc::Service>,
);

fn open(
    prefix: &str,
    camera: &CameraConfig,
    policy: JournalPolicy,
) -> Result<CameraPorts, IpcError> {
    let service_error = |cause: String| IpcError::Service {
        service: services::name(prefix, services::CAMERA),
        cause,
    };
    let node = NodeBuilder::new()
        .name(&node_name(CAMERA_NODE_NAME).map_err(service_error)?)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|cause| IpcError::Node {
            node: CAMERA_NODE_NAME,
            cause,
        })?;
    let (text, _) = service_name(prefix, services::CAMERA).map_err(service_error)?;
    let service = camera_service(&node, prefix)?;
    let frame_len = camera.width as usize * camera.height as usize * 3;
    let publisher = service
        .publisher_builder()
        .initial_max_slice_len(frame_len.max(1))
        .max_loaned_samples(1)
        .backpressure_strategy(BackpressureStrategy::DiscardData)
        .set_backpressure_handler(policy.handler())
        .create()
        .map_err(|e| IpcError::Port {
            service: text,
            port: "publisher",
            cause: format!("{e:?}"),
        })?;
    Ok((service, publisher, node))
}
