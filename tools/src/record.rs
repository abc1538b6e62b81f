//! `mimic record`: the daemon's journal, scene, configuration and camera into
//! an MCAP recording (format: [`mimic_tools::recording`]).
//!
//! Three threads. This one only drains the subscribers (journal, camera,
//! scene), detects loss and hands on copies: journal messages and scene
//! revisions to the writer thread, camera frames to the vision thread. The
//! vision thread finds the marker in each frame (and with `--images` encodes
//! it as PNG) and hands the results to the writer thread, which encodes JSON
//! and writes the file. So neither a slow disk nor a slow tracker stalls the
//! draining. The queues are bounded: under the virtual clock a full queue
//! blocks (the journal and the camera then hold the daemon back and nothing is
//! lost); under the real-time clock a full queue drops the message, counted and
//! reported, because the daemon does not wait for anyone.

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::Context;
use mimic_client::ClientError;
use mimic_client::streams::{CameraSubscriber, Frame, Journal, JournalBatch, Latest};
use mimic_config::{ClockKind, DaemonConfig};
use mimic_shm_types::{
    CommandKind, CommandRecord, ConfigSample, FrameFormat, GoalEvent, ReplyStatus, SceneSample,
    StateSample, services,
};
use mimic_tools::marker::MarkerEye;
use mimic_tools::recording::{
    EndReason, MarkerRecord, RecorderCounters, RecordingError, RecordingInfo, RecordingWriter,
    WriteSummary, encode_png,
};

use crate::cli::RecordArgs;
use crate::json;
use crate::output::{Exit, Out};
use crate::watch::{GapDetector, interrupt_flag};

/// Messages the queue to the writer holds (about 10 MB).
const QUEUE: usize = 16 * 1024;
/// Camera frames the queue to the vision thread holds (about 90 MB of
/// 800 x 600 images, 2.5 s at 25 frames a second).
const VISION_QUEUE: usize = 64;
/// Sleep between polls when nothing arrived.
const POLL: Duration = Duration::from_micros(200);
/// With nothing arriving for this long, check that the daemon is alive.
const LIVENESS: Duration = Duration::from_millis(250);
/// How often to look for a new scene revision.
const SCENE_POLL: Duration = Duration::from_millis(50);
/// After the last cycle, how long to wait for the camera frames up to it.
const FINAL_GRACE: Duration = Duration::from_millis(300);
/// Longest wait for the configuration, the scene and the first state.
const STARTUP: Duration = Duration::from_secs(3);
/// Most frames taken from the camera per loop iteration.
const FRAMES_PER_POLL: usize = 64;
/// Most loss warnings printed per second (the rest are counted, then summed up).
const WARNINGS_PER_SECOND: u32 = 5;

/// One item for the writer thread. State samples, the bulk, travel by value
/// (boxing them would allocate a thousand times a second).
#[derive(Debug)]
#[allow(clippy::large_enum_variant)]
enum Item {
    State(StateSample),
    Event(GoalEvent),
    Command(Box<CommandRecord>),
    Scene(Box<SceneSample>),
    Marker(MarkerRecord),
    /// A camera image, PNG-encoded, taken at `cycle`.
    Png {
        cycle: u64,
        png: Vec<u8>,
    },
    /// The last item: the counters to store.
    End(RecorderCounters),
}

/// The last cycle to record, exclusive: `seconds` of control time after `first`.
pub fn end_cycle(first: u64, seconds: Option<f64>, period_s: f64) -> u64 {
    match seconds {
        Some(s) if period_s > 0.0 && period_s.is_finite() => {
            let cycles = (s / period_s).round().max(1.0);
            if cycles >= u64::MAX as f64 {
                u64::MAX
            } else {
                first.saturating_add(cycles as u64)
            }
        }
        _ => u64::MAX,
    }
}

/// Loss accounting: gaps in state cycles and frame numbers, queue drops.
#[derive(Debug, Default)]
pub struct Losses {
    states: GapDetector,
    frames: GapDetector,
    /// State samples missing.
    pub lost_states: u64,
    /// Camera frames missing.
    pub lost_frames: u64,
    /// Messages dropped because the queue was full.
    pub dropped: u64,
    /// Images dropped (queue full or over the image budget, or not encodable).
    pub dropped_images: u64,
}

/// One loss, as it happens.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Loss {
    /// `missed` state samples after cycle `after`.
    States {
        /// Last cycle before the gap.
        after: u64,
        /// Samples missing.
        missed: u64,
    },
    /// `missed` frames after frame `after`.
    Frames {
        /// Last frame before the gap.
        after: u64,
        /// Frames missing.
        missed: u64,
    },
    /// The writer queue was full: a message of this kind was dropped.
    Dropped(&'static str),
    /// An image was not stored.
    Image(&'static str),
    /// A camera frame was dropped before tracking (its marker is not recorded).
    Frame(u64),
}

impl Loss {
    /// A line for stderr.
    pub fn describe(&self) -> String {
        match self {
            Loss::States { after, missed } => format!(
                "{missed} state samples lost after cycle {after} (the daemon's journal overflowed: under the real-time clock the daemon does not wait for a slow recorder)"
            ),
            Loss::Frames { after, missed } => format!(
                "{missed} camera frames lost after frame {after} (the camera stream overflowed)"
            ),
            Loss::Dropped(what) => format!(
                "a {what} was dropped: the disk writer fell behind and its queue of {QUEUE} messages is full"
            ),
            Loss::Image(why) => format!("a camera image was not stored: {why}"),
            Loss::Frame(frame) => format!(
                "camera frame {frame} was dropped: the marker tracker fell behind and its queue of {VISION_QUEUE} frames is full"
            ),
        }
    }
}

impl Losses {
    /// Records state `cycle`; the loss if cycles before it are missing.
    pub fn state(&mut self, cycle: u64) -> Option<Loss> {
        let (after, missed) = self.states.next(cycle)?;
        self.lost_states += missed;
        Some(Loss::States { after, missed })
    }

    /// Records camera frame `frame`; the loss if frames before it are missing.
    pub fn frame(&mut self, frame: u64) -> Option<Loss> {
        let (after, missed) = self.frames.next(frame)?;
        self.lost_frames += missed;
        Some(Loss::Frames { after, missed })
    }

    /// The counters to store, ended by `ended_by`.
    pub fn counters(&self, ended_by: EndReason) -> RecorderCounters {
        RecorderCounters {
            lost_states: self.lost_states,
            lost_frames: self.lost_frames,
            dropped: self.dropped,
            dropped_images: self.dropped_images,
            ended_by,
        }
    }
}

/// Prints loss warnings to stderr, at most [`WARNINGS_PER_SECOND`] a second.
#[derive(Debug)]
struct Warnings {
    window: Instant,
    printed: u32,
    suppressed: u64,
}

impl Warnings {
    fn new() -> Self {
        Warnings {
            window: Instant::now(),
            printed: 0,
            suppressed: 0,
        }
    }

    fn loss(&mut self, loss: &Loss) {
        if self.window.elapsed() >= Duration::from_secs(1) {
            self.flush();
            self.window = Instant::now();
            self.printed = 0;
        }
        if self.printed < WARNINGS_PER_SECOND {
            self.printed += 1;
            warn(&format!("DATA LOST: {}", loss.describe()));
        } else {
            self.suppressed += 1;
        }
    }

    fn flush(&mut self) {
        if self.suppressed > 0 {
            warn(&format!(
                "DATA LOST: {} more losses in the last second (not listed one by one)",
                self.suppressed
            ));
            self.suppressed = 0;
        }
    }
}

/// A line on stderr.
fn warn(text: &str) {
    // Nothing sensible is left to do if stderr is closed.
    let _ = writeln!(std::io::stderr(), "mimic record: {text}");
}

/// A bounded queue to another thread.
struct Queue<T> {
    tx: SyncSender<T>,
    /// Block when full (virtual clock) instead of dropping.
    block: bool,
}

impl<T> Clone for Queue<T> {
    fn clone(&self) -> Self {
        Queue {
            tx: self.tx.clone(),
            block: self.block,
        }
    }
}

/// The receiving thread is gone (it failed; its error comes with the join).
struct WriterGone;

impl<T> Queue<T> {
    /// Sends `item`; `Ok(Some(item))` when the queue was full and the item is
    /// dropped.
    fn send(&self, item: T) -> Result<Option<T>, WriterGone> {
        if self.block {
            return self.tx.send(item).map(|()| None).map_err(|_| WriterGone);
        }
        match self.tx.try_send(item) {
            Ok(()) => Ok(None),
            Err(TrySendError::Full(item)) => Ok(Some(item)),
            Err(TrySendError::Disconnected(_)) => Err(WriterGone),
        }
    }
}

impl Queue<Item> {
    /// Sends `item`; a drop is counted in `losses` and returned.
    fn push(&self, item: Item, losses: &mut Losses) -> Result<Option<Loss>, WriterGone> {
        let Some(item) = self.send(item)? else {
            return Ok(None);
        };
        let what = match item {
            Item::State(_) => "state sample",
            Item::Event(_) => "goal event",
            Item::Command(_) => "command record",
            Item::Scene(_) => "scene revision",
            Item::Marker(_) => "marker observation",
            Item::Png { .. } => "camera image",
            Item::End(_) => "end marker",
        };
        if matches!(item, Item::Png { .. }) {
            losses.dropped_images += 1;
            Ok(Some(Loss::Image(
                "the disk writer fell behind and its queue is full",
            )))
        } else {
            losses.dropped += 1;
            Ok(Some(Loss::Dropped(what)))
        }
    }

    /// The last item; blocks until the writer takes it.
    fn end(&self, counters: RecorderCounters) {
        // A writer that is gone has its own error to report.
        let _ = self.tx.send(Item::End(counters));
    }
}

/// The vision thread: each frame to a marker observation (and a PNG with
/// `images`), handed to the writer. Returns its own losses (drops, images it
/// could not encode) when the frame queue closes.
fn vision_loop(
    mut eye: MarkerEye,
    frames: Receiver<Box<Frame>>,
    writer: Queue<Item>,
    images: bool,
) -> Losses {
    let mut losses = Losses::default();
    let mut warnings = Warnings::new();
    for frame in frames.iter() {
        let h = frame.header;
        let marker = eye.observe(&h, &frame.pixels);
        match writer.push(Item::Marker(marker), &mut losses) {
            Ok(Some(loss)) => warnings.loss(&loss),
            Ok(None) => {}
            Err(WriterGone) => break,
        }
        if !images || h.format() != Some(FrameFormat::Rgb8) {
            continue;
        }
        match encode_png(h.width, h.height, h.stride as usize, &frame.pixels) {
            Ok(png) => match writer.push(
                Item::Png {
                    cycle: h.cycle,
                    png,
                },
                &mut losses,
            ) {
                Ok(Some(loss)) => warnings.loss(&loss),
                Ok(None) => {}
                Err(WriterGone) => break,
            },
            Err(e) => {
                losses.dropped_images += 1;
                warnings.loss(&Loss::Image("PNG encoding failed (see the log line)"));
                tracing::warn!(frame = h.frame, "camera frame not stored as PNG: {e}");
            }
        }
    }
    warnings.flush();
    losses
}

/// What the writer thread returns.
type WriterResult = Result<(WriteSummary, RecorderCounters), RecordingError>;

/// The writer thread: takes items until `End` (or the queue closes), writes
/// them, finalises the file.
fn write_loop(mut writer: RecordingWriter, rx: Receiver<Item>) -> WriterResult {
    let mut counters = None;
    let mut failure = None;
    for item in rx.iter() {
        let written = match item {
            Item::State(s) => writer.write_state(&s),
            Item::Event(e) => writer.write_event(&e),
            Item::Command(c) => writer.write_command(&c),
            Item::Scene(s) => writer.write_scene(&s),
            Item::Marker(m) => writer.write_marker(&m),
            Item::Png { cycle, png } => writer.write_png(cycle, &png),
            Item::End(c) => {
                counters = Some(c);
                break;
            }
        };
        if let Err(e) = written {
            failure = Some(e);
            break;
        }
    }
    // Unblock the draining thread before finishing the file.
    drop(rx);
    let mut counters = counters.unwrap_or(RecorderCounters::clean(EndReason::WriteError));
    if failure.is_some() {
        counters.ended_by = EndReason::WriteError;
    }
    let finished = writer.finish(&counters);
    match (failure, finished) {
        (Some(e), _) | (None, Err(e)) => Err(e),
        (None, Ok(summary)) => Ok((summary, counters)),
    }
}

/// The newest sample of a kept-latest service, `None` if nothing new.
fn poll_latest<T: core::fmt::Debug + Copy + iceoryx2::prelude::ZeroCopySend>(
    latest: &mut Latest<T>,
    what: &'static str,
) -> Result<Option<T>, ClientError> {
    latest.try_latest().map_err(|e| match e {
        ClientError::Ipc(cause) => ClientError::Ipc(format!("{what}: {cause}")),
        other => other,
    })
}

/// Runs `record`.
pub fn run(prefix: &str, args: &RecordArgs) -> anyhow::Result<Exit> {
    let interrupted = interrupt_flag()?;
    // The journal (and, just before it, the camera: a frame is published a
    // few milliseconds after its cycle's state) first: nothing published
    // after this is missed.
    let camera = CameraSubscriber::open(prefix);
    let mut journal = Journal::open(prefix)?;
    let mut camera = match camera {
        Ok(c) => Some(c),
        Err(e) => {
            warn(&format!(
                "warning: no camera frames will be recorded: subscribing to the camera failed ({e})"
            ));
            None
        }
    };
    let mut config_latest = Latest::<ConfigSample>::open(prefix, services::CONFIG)
        .context("subscribing to the daemon's configuration")?;
    let alive = || journal.daemon_alive();
    let config_sample = config_latest
        .wait(STARTUP, "the daemon's configuration", alive)
        .context("reading the daemon's configuration")?;
    let config_text = config_sample
        .text()
        .context("the daemon's configuration is not valid UTF-8 text")?
        .to_owned();
    let clock = match DaemonConfig::from_toml(&config_text) {
        Ok(c) => Some(c.clock),
        Err(e) => {
            warn(&format!(
                "warning: the daemon's configuration does not parse with this mimic ({e}); recording anyway, but `mimic replay --verify` will fail on this file"
            ));
            None
        }
    };
    let block = clock == Some(ClockKind::Virtual);
    let mut scene_latest =
        Latest::<SceneSample>::open(prefix, services::SCENE).context("subscribing to the scene")?;
    let first_scene = scene_latest
        .wait(STARTUP, "the scene", || journal.daemon_alive())
        .context("reading the scene")?;
    let eye = MarkerEye::new().context("setting up the marker tracker")?;

    // The first state gives the period and the first cycle.
    let mut batch = JournalBatch::default();
    let start = Instant::now();
    while batch.states.is_empty() {
        journal.drain(&mut batch)?;
        if interrupted.load(Ordering::Relaxed) {
            return Err(anyhow::anyhow!(
                "interrupted before the first state sample arrived"
            ));
        }
        if start.elapsed() >= STARTUP {
            if !journal.daemon_alive() {
                return Err(ClientError::NoDaemon {
                    prefix: prefix.to_owned(),
                }
                .into());
            }
            return Err(anyhow::anyhow!(
                "the daemon published no state sample on its journal within {STARTUP:?}: is it a mimicd of this contract version (v{})?",
                mimic_shm_types::VERSION
            ));
        }
        std::thread::sleep(POLL);
    }
    let first = batch.states[0];
    let period_s = first.period_s;
    let end = end_cycle(first.cycle, args.seconds, period_s);

    let info = RecordingInfo::new(prefix, &config_text, period_s);
    let writer = RecordingWriter::create(&args.out, &info)?;
    let path = writer.path().to_owned();
    let (tx, rx) = mpsc::sync_channel(QUEUE);
    let queue = Queue { tx, block };
    let writer_thread: JoinHandle<WriterResult> = std::thread::Builder::new()
        .name("mimic-record-writer".into())
        .spawn(move || write_loop(writer, rx))
        .context("starting the writer thread")?;
    let (frame_tx, frame_rx) = mpsc::sync_channel(VISION_QUEUE);
    let frames = Queue {
        tx: frame_tx,
        block,
    };
    let vision_queue = queue.clone();
    let images = args.images;
    let vision_thread: JoinHandle<Losses> = std::thread::Builder::new()
        .name("mimic-record-vision".into())
        .spawn(move || vision_loop(eye, frame_rx, vision_queue, images))
        .context("starting the marker-tracking thread")?;
    if !args.json {
        warn(&format!(
            "recording prefix '{prefix}' from cycle {} to {path}{} (Ctrl-C to stop)",
            first.cycle,
            match args.seconds {
                Some(s) => format!(" for {s} s of control time"),
                None => String::new(),
            }
        ));
    }

    let mut drain = Drain {
        queue: &queue,
        frames,
        losses: Losses::default(),
        warnings: Warnings::new(),
        first_cycle: first.cycle,
        end_cycle: end,
        reached_end: false,
        frame_past_end: false,
        scene_dirty: false,
        last_revision: None,
        images: args.images,
        point_frames_noted: false,
    };
    let ended_by = drain.run(
        &mut batch,
        &mut journal,
        &mut camera,
        &mut scene_latest,
        &interrupted,
        first_scene,
    );
    drain.warnings.flush();
    let (ended_by, drain_error) = match ended_by {
        Ok(e) => (e, None),
        Err(Stop::WriterGone) => (EndReason::WriteError, None),
        Err(Stop::Client(e)) => (EndReason::DaemonGone, Some(e)),
    };
    // Close the frame queue, let the vision thread hand over what it holds,
    // then end the file with everyone's counters.
    let Drain { frames, losses, .. } = drain;
    drop(frames);
    let mut losses = losses;
    match vision_thread.join() {
        Ok(vision) => {
            losses.dropped += vision.dropped;
            losses.dropped_images += vision.dropped_images;
        }
        Err(_) => warn("the marker-tracking thread panicked; markers may be missing"),
    }
    queue.end(losses.counters(ended_by));
    drop(queue);
    let (summary, counters) = match writer_thread.join() {
        Ok(Ok(done)) => done,
        Ok(Err(e)) => {
            return Err(anyhow::Error::new(e).context(format!(
                "writing {path} failed; the file holds what was written until then"
            )));
        }
        Err(_) => return Err(anyhow::anyhow!("the writer thread of {path} panicked")),
    };
    if let Some(e) = drain_error {
        warn(&format!(
            "stopped reading the daemon: {e}; the recording is finalised with what arrived"
        ));
    }
    report(&path, &summary, &counters, args.json)?;
    Ok(if counters.lost_data() {
        Exit::DataLost
    } else {
        Exit::Success
    })
}

/// Why the draining loop stopped early.
enum Stop {
    WriterGone,
    Client(ClientError),
}

impl From<WriterGone> for Stop {
    fn from(_: WriterGone) -> Self {
        Stop::WriterGone
    }
}

impl From<ClientError> for Stop {
    fn from(e: ClientError) -> Self {
        Stop::Client(e)
    }
}

/// The draining side's state.
struct Drain<'q> {
    queue: &'q Queue<Item>,
    frames: Queue<Box<Frame>>,
    losses: Losses,
    warnings: Warnings,
    /// First recorded state's cycle: frames taken before it are not part of
    /// the recording (the camera is subscribed a moment before the journal).
    first_cycle: u64,
    end_cycle: u64,
    reached_end: bool,
    frame_past_end: bool,
    scene_dirty: bool,
    last_revision: Option<u64>,
    images: bool,
    point_frames_noted: bool,
}

impl Drain<'_> {
    fn push(&mut self, item: Item) -> Result<(), WriterGone> {
        if let Some(loss) = self.queue.push(item, &mut self.losses)? {
            self.warnings.loss(&loss);
        }
        Ok(())
    }

    /// Hands the batch over; true if anything was in it.
    fn batch(&mut self, batch: &JournalBatch) -> Result<bool, WriterGone> {
        for s in &batch.states {
            if s.cycle >= self.end_cycle {
                self.reached_end = true;
                continue;
            }
            if let Some(loss) = self.losses.state(s.cycle) {
                self.warnings.loss(&loss);
            }
            self.push(Item::State(*s))?;
        }
        for e in &batch.events {
            if e.cycle < self.end_cycle {
                self.push(Item::Event(*e))?;
            }
        }
        for c in &batch.commands {
            if c.reply.cycle >= self.end_cycle {
                continue;
            }
            let scene_change = matches!(
                CommandKind::from_code(c.request.kind),
                Some(CommandKind::AddObstacle | CommandKind::RemoveObstacle)
            ) && c.reply.status == ReplyStatus::Accepted.code();
            self.scene_dirty |= scene_change;
            self.push(Item::Command(Box::new(*c)))?;
        }
        Ok(!batch.is_empty())
    }

    fn frame(&mut self, frame: Frame) -> Result<(), WriterGone> {
        let h = frame.header;
        if h.cycle >= self.end_cycle {
            self.frame_past_end = true;
            return Ok(());
        }
        if h.cycle < self.first_cycle {
            return Ok(());
        }
        if let Some(loss) = self.losses.frame(h.frame) {
            self.warnings.loss(&loss);
        }
        if self.images && h.format() == Some(FrameFormat::Point) && !self.point_frames_noted {
            self.point_frames_noted = true;
            warn(
                "note: --images, but the camera sends point frames (fast mode) without pixels: only marker points are recorded; start the daemon with camera.mode = \"render\" for images",
            );
        }
        if self.frames.send(Box::new(frame))?.is_some() {
            self.losses.dropped += 1;
            self.warnings.loss(&Loss::Frame(h.frame));
        }
        Ok(())
    }

    fn scene(&mut self, scene: SceneSample) -> Result<(), WriterGone> {
        if self.last_revision != Some(scene.revision) && scene.header.check().is_ok() {
            self.last_revision = Some(scene.revision);
            self.push(Item::Scene(Box::new(scene)))?;
        }
        Ok(())
    }

    /// Takes up to [`FRAMES_PER_POLL`] waiting frames; true if any arrived.
    fn take_frames(&mut self, camera: &mut Option<CameraSubscriber>) -> Result<bool, Stop> {
        let Some(cam) = camera.as_mut() else {
            return Ok(false);
        };
        let mut any = false;
        for _ in 0..FRAMES_PER_POLL {
            match cam.next_frame(Duration::ZERO) {
                Ok(Some(f)) => {
                    any = true;
                    self.frame(f)?;
                }
                Ok(None) => break,
                Err(ClientError::NoDaemon { .. }) => break,
                Err(e) => {
                    warn(&format!(
                        "warning: camera frames are no longer recorded: {e}"
                    ));
                    *camera = None;
                    break;
                }
            }
        }
        Ok(any)
    }

    /// One last look at everything that already arrived.
    fn final_drain(
        &mut self,
        batch: &mut JournalBatch,
        journal: &mut Journal,
        camera: &mut Option<CameraSubscriber>,
    ) -> Result<(), Stop> {
        batch.clear();
        journal.drain(batch)?;
        self.batch(batch)?;
        self.take_frames(camera)?;
        Ok(())
    }

    fn run(
        &mut self,
        batch: &mut JournalBatch,
        journal: &mut Journal,
        camera: &mut Option<CameraSubscriber>,
        scene_latest: &mut Latest<SceneSample>,
        interrupted: &AtomicBool,
        first_scene: SceneSample,
    ) -> Result<EndReason, Stop> {
        self.scene(first_scene)?;
        self.batch(batch)?;
        let mut last_arrival = Instant::now();
        let mut last_scene_poll = Instant::now();
        let mut end_seen_at: Option<Instant> = None;
        loop {
            if interrupted.load(Ordering::Relaxed) {
                // What already arrived belongs to the recording.
                self.final_drain(batch, journal, camera)?;
                return Ok(EndReason::Interrupted);
            }
            batch.clear();
            journal.drain(batch)?;
            let mut any = self.batch(batch)?;
            any |= self.take_frames(camera)?;
            if self.scene_dirty || last_scene_poll.elapsed() >= SCENE_POLL {
                self.scene_dirty = false;
                last_scene_poll = Instant::now();
                if let Some(s) = poll_latest(scene_latest, "the scene")? {
                    self.scene(s)?;
                }
            }
            if self.reached_end {
                // Wait (briefly) for the frames taken up to the last cycle.
                let since = *end_seen_at.get_or_insert_with(Instant::now);
                if camera.is_none() || self.frame_past_end || since.elapsed() >= FINAL_GRACE {
                    return Ok(EndReason::Duration);
                }
            }
            if any {
                last_arrival = Instant::now();
                continue;
            }
            if last_arrival.elapsed() >= LIVENESS {
                if !journal.daemon_alive() {
                    self.final_drain(batch, journal, camera)?;
                    return Ok(EndReason::DaemonGone);
                }
                last_arrival = Instant::now();
            }
            std::thread::sleep(POLL);
        }
    }
}

/// The final summary: stdout (text or JSON), and a loud stderr line on loss.
fn report(
    path: &str,
    summary: &WriteSummary,
    counters: &RecorderCounters,
    as_json: bool,
) -> anyhow::Result<()> {
    let mut out = Out::new();
    if as_json {
        out.json(&json::record_summary(path, summary, counters))?;
    } else {
        let span = match (summary.first_cycle, summary.last_cycle) {
            (Some(a), Some(b)) => format!("{} cycles ({a}..={b})", b - a + 1),
            _ => "no cycles".to_owned(),
        };
        let why = match counters.ended_by {
            EndReason::Duration => "the requested control time was recorded",
            EndReason::Interrupted => "interrupted (Ctrl-C)",
            EndReason::DaemonGone => "the daemon went away",
            EndReason::WriteError => "writing failed",
            EndReason::Finished => "finished",
        };
        out.line(&format!(
            "recorded {span} to {path}: {} states, {} commands, {} goal events, {} scene revisions, {} marker observations, {} images; ended: {why}",
            summary.states,
            summary.commands,
            summary.events,
            summary.scenes,
            summary.markers,
            summary.images
        ))?;
        if !counters.lost_data() {
            out.line("nothing was lost")?;
        }
    }
    out.flush()?;
    if counters.lost_data() {
        warn(&format!(
            "DATA LOST in this recording: {} state samples, {} camera frames, {} messages the writer could not keep up with, {} images (stored in the file's 'recording' metadata)",
            counters.lost_states, counters.lost_frames, counters.dropped, counters.dropped_images
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_end_is_counted_in_control_cycles() {
        assert_eq!(end_cycle(100, Some(2.0), 0.001), 2100);
        assert_eq!(end_cycle(100, Some(0.0001), 0.001), 101);
        assert_eq!(end_cycle(100, None, 0.001), u64::MAX);
        assert_eq!(end_cycle(100, Some(1.0), 0.0), u64::MAX);
        assert_eq!(end_cycle(u64::MAX - 5, Some(1.0), 0.001), u64::MAX);
    }

    #[test]
    fn gaps_in_states_and_frames_are_losses() {
        let mut l = Losses::default();
        assert_eq!(l.state(10), None);
        assert_eq!(l.state(11), None);
        assert_eq!(
            l.state(15),
            Some(Loss::States {
                after: 11,
                missed: 3
            })
        );
        assert_eq!(l.state(16), None);
        assert_eq!(l.frame(0), None);
        assert_eq!(
            l.frame(2),
            Some(Loss::Frames {
                after: 0,
                missed: 1
            })
        );
        assert_eq!(l.frame(3), None);
        let c = l.counters(EndReason::Interrupted);
        assert_eq!((c.lost_states, c.lost_frames, c.dropped), (3, 1, 0));
        assert!(c.lost_data());
        assert!(!Losses::default().counters(EndReason::Duration).lost_data());
        assert!(
            Loss::States {
                after: 1,
                missed: 2
            }
            .describe()
            .contains("2 state samples lost after cycle 1")
        );
    }

    #[test]
    fn a_full_queue_drops_and_counts_unless_it_blocks() {
        let (tx, rx) = mpsc::sync_channel(1);
        let q = Queue { tx, block: false };
        let mut losses = Losses::default();
        let s = StateSample::zeroed();
        assert!(matches!(q.push(Item::State(s), &mut losses), Ok(None)));
        assert!(matches!(
            q.push(Item::State(s), &mut losses),
            Ok(Some(Loss::Dropped("state sample")))
        ));
        assert_eq!(losses.dropped, 1);
        drop(rx);
        assert!(q.push(Item::State(s), &mut losses).is_err());
    }
}
