//! [`RecordingWriter`]: encodes wire structs as JSON messages into an MCAP file.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions};
use mimic_shm_types::{CommandRecord, GoalEvent, SceneSample, StateSample};

use super::schema::{self, CHANNELS, MESSAGE_ENCODING, SCHEMA_ENCODING};
use super::{
    FORMAT_VERSION, METADATA_DAEMON, METADATA_RECORDING, MarkerRecord, PROFILE, RecorderCounters,
    RecordingError, RecordingInfo, TOPIC_CAMERA, TOPIC_COMMANDS, TOPIC_GOAL_EVENTS, TOPIC_MARKERS,
    TOPIC_SCENE, TOPIC_STATE, counters_metadata, log_time_ns,
};

/// What a writer has written so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WriteSummary {
    /// State samples.
    pub states: u64,
    /// Command records.
    pub commands: u64,
    /// Goal events.
    pub events: u64,
    /// Scene revisions.
    pub scenes: u64,
    /// Marker observations.
    pub markers: u64,
    /// Camera images.
    pub images: u64,
    /// Cycle of the first state sample.
    pub first_cycle: Option<u64>,
    /// Cycle of the last state sample.
    pub last_cycle: Option<u64>,
}

/// Channel slots, in the order of [`CHANNELS`].
const STATE: usize = 0;
const COMMANDS: usize = 1;
const EVENTS: usize = 2;
const SCENE: usize = 3;
const MARKERS: usize = 4;
const CAMERA: usize = 5;

/// Writes a mimic recording (see the [module docs](super)).
///
/// Every `write_*` appends one message; [`RecordingWriter::finish`] writes the
/// `recording` metadata and the MCAP summary. A writer dropped without
/// `finish` still closes the file as a valid MCAP, but without the
/// `recording` record (the reader reports it as not finalised).
pub struct RecordingWriter {
    path: String,
    mcap: mcap::Writer<BufWriter<File>>,
    period_s: f64,
    channels: [Option<u16>; 6],
    sequence: [u32; 6],
    buf: Vec<u8>,
    summary: WriteSummary,
}

impl std::fmt::Debug for RecordingWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RecordingWriter")
            .field("path", &self.path)
            .field("summary", &self.summary)
            .finish_non_exhaustive()
    }
}

impl RecordingWriter {
    /// Creates (or truncates) `path` and writes the header, the `mimicd`
    /// metadata and the channels. The camera channel is added with the first
    /// image.
    pub fn create(path: &Path, info: &RecordingInfo) -> Result<Self, RecordingError> {
        let shown = path.display().to_string();
        let file = File::create(path).map_err(|source| RecordingError::Io {
            what: "cannot create",
            path: shown.clone(),
            source,
        })?;
        let options = WriteOptions::new()
            .compression(Some(Compression::Lz4))
            .profile(PROFILE)
            .library(concat!("mimic-tools/", env!("CARGO_PKG_VERSION")));
        let mcap = options
            .create(BufWriter::with_capacity(1 << 20, file))
            .map_err(|e| RecordingError::mcap(format!("starting {shown}"), e))?;
        let mut w = RecordingWriter {
            path: shown,
            mcap,
            period_s: info.period_s,
            channels: [None; 6],
            sequence: [0; 6],
            buf: Vec::with_capacity(64 * 1024),
            summary: WriteSummary::default(),
        };
        let mut meta = BTreeMap::new();
        meta.insert("config".to_owned(), info.config_toml.clone());
        meta.insert("prefix".to_owned(), info.prefix.clone());
        meta.insert("period_s".to_owned(), format!("{:?}", info.period_s));
        meta.insert(
            "contract_version".to_owned(),
            info.contract_version.to_string(),
        );
        meta.insert("format_version".to_owned(), FORMAT_VERSION.to_string());
        meta.insert(
            "recorder".to_owned(),
            concat!("mimic-tools ", env!("CARGO_PKG_VERSION")).to_owned(),
        );
        w.mcap
            .write_metadata(&Metadata {
                name: METADATA_DAEMON.to_owned(),
                metadata: meta,
            })
            .map_err(|e| w.error("writing the mimicd metadata", e))?;
        for slot in [STATE, COMMANDS, EVENTS, SCENE, MARKERS] {
            w.channel(slot)?;
        }
        Ok(w)
    }

    /// The file being written.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Counts so far.
    pub fn summary(&self) -> WriteSummary {
        self.summary
    }

    fn error(&self, what: &str, e: mcap::McapError) -> RecordingError {
        RecordingError::mcap(format!("{what} ({})", self.path), e)
    }

    fn channel(&mut self, slot: usize) -> Result<u16, RecordingError> {
        if let Some(id) = self.channels[slot] {
            return Ok(id);
        }
        let spec = CHANNELS[slot];
        let schema = schema::schema_json(spec.topic)
            .map(|v| v.to_string())
            .unwrap_or_default();
        let schema_id = self
            .mcap
            .add_schema(spec.schema_name, SCHEMA_ENCODING, schema.as_bytes())
            .map_err(|e| self.error("adding a schema", e))?;
        let id = self
            .mcap
            .add_channel(schema_id, spec.topic, MESSAGE_ENCODING, &BTreeMap::new())
            .map_err(|e| self.error("adding a channel", e))?;
        self.channels[slot] = Some(id);
        Ok(id)
    }

    /// Writes the JSON in `self.buf` to `slot` at control cycle `cycle`.
    fn emit(&mut self, slot: usize, cycle: u64) -> Result<(), RecordingError> {
        let channel_id = self.channel(slot)?;
        let time = log_time_ns(cycle, self.period_s);
        let sequence = self.sequence[slot];
        self.sequence[slot] = sequence.wrapping_add(1);
        let header = MessageHeader {
            channel_id,
            sequence,
            log_time: time,
            publish_time: time,
        };
        self.mcap
            .write_to_known_channel(&header, &self.buf)
            .map_err(|e| {
                RecordingError::mcap(
                    format!("writing to {} ({})", CHANNELS[slot].topic, self.path),
                    e,
                )
            })
    }

    fn encode(
        &mut self,
        topic: &'static str,
        encode: impl FnOnce(&mut Vec<u8>) -> serde_json::Result<()>,
    ) -> Result<(), RecordingError> {
        self.buf.clear();
        encode(&mut self.buf).map_err(|e| RecordingError::Encode {
            topic,
            reason: e.to_string(),
        })
    }

    /// Appends a state sample.
    pub fn write_state(&mut self, s: &StateSample) -> Result<(), RecordingError> {
        self.encode(TOPIC_STATE, |b| schema::encode_state(s, b))?;
        self.emit(STATE, s.cycle)?;
        let sum = &mut self.summary;
        sum.states += 1;
        sum.first_cycle.get_or_insert(s.cycle);
        sum.last_cycle = Some(s.cycle);
        Ok(())
    }

    /// Appends a command record (log time: the cycle it took effect at).
    pub fn write_command(&mut self, c: &CommandRecord) -> Result<(), RecordingError> {
        self.encode(TOPIC_COMMANDS, |b| schema::encode_command(c, b))?;
        self.emit(COMMANDS, c.reply.cycle)?;
        self.summary.commands += 1;
        Ok(())
    }

    /// Appends a goal event.
    pub fn write_event(&mut self, e: &GoalEvent) -> Result<(), RecordingError> {
        self.encode(TOPIC_GOAL_EVENTS, |b| schema::encode_event(e, b))?;
        self.emit(EVENTS, e.cycle)?;
        self.summary.events += 1;
        Ok(())
    }

    /// Appends a scene revision.
    pub fn write_scene(&mut self, s: &SceneSample) -> Result<(), RecordingError> {
        self.encode(TOPIC_SCENE, |b| schema::encode_scene(s, b))?;
        self.emit(SCENE, s.cycle)?;
        self.summary.scenes += 1;
        Ok(())
    }

    /// Appends a marker observation.
    pub fn write_marker(&mut self, m: &MarkerRecord) -> Result<(), RecordingError> {
        self.encode(TOPIC_MARKERS, |b| schema::encode_marker(m, b))?;
        self.emit(MARKERS, m.cycle)?;
        self.summary.markers += 1;
        Ok(())
    }

    /// Appends a camera image, already PNG-encoded, taken at `cycle`.
    pub fn write_png(&mut self, cycle: u64, png: &[u8]) -> Result<(), RecordingError> {
        let time = log_time_ns(cycle, self.period_s);
        self.encode(TOPIC_CAMERA, |b| schema::encode_image(png, time, b))?;
        self.emit(CAMERA, cycle)?;
        self.summary.images += 1;
        Ok(())
    }

    /// Writes the `recording` metadata with `counters` and the MCAP summary,
    /// and closes the file.
    pub fn finish(mut self, counters: &RecorderCounters) -> Result<WriteSummary, RecordingError> {
        let metadata = Metadata {
            name: METADATA_RECORDING.to_owned(),
            metadata: counters_metadata(counters, &self.summary),
        };
        self.mcap
            .write_metadata(&metadata)
            .map_err(|e| self.error("writing the recording metadata", e))?;
        self.mcap
            .finish()
            .map_err(|e| self.error("finishing the file", e))?;
        Ok(self.summary)
    }
}

/// Encodes RGB8 pixels (`stride` bytes per row) as a PNG, with the fast
/// DEFLATE setting (camera frames are mostly flat colours, which it packs
/// well).
pub fn encode_png(
    width: u32,
    height: u32,
    stride: usize,
    pixels: &[u8],
) -> Result<Vec<u8>, String> {
    let row = 3 * width as usize;
    if stride < row || pixels.len() < stride * (height as usize).saturating_sub(1) + row {
        return Err(format!(
            "{} bytes of pixels do not hold {width} x {height} RGB8 with stride {stride}",
            pixels.len()
        ));
    }
    let contiguous;
    let data: &[u8] = if stride == row {
        &pixels[..row * height as usize]
    } else {
        contiguous = pixels
            .chunks(stride)
            .take(height as usize)
            .flat_map(|r| &r[..row])
            .copied()
            .collect::<Vec<u8>>();
        &contiguous
    };
    let mut out = Vec::with_capacity(data.len() / 8);
    let mut encoder = png::Encoder::new(&mut out, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Fast);
    let mut writer = encoder.write_header().map_err(|e| e.to_string())?;
    writer.write_image_data(data).map_err(|e| e.to_string())?;
    writer.finish().map_err(|e| e.to_string())?;
    Ok(out)
}

/// Decodes an RGB8 or RGBA8 PNG into RGB8 pixels: `(width, height, pixels)`.
pub fn decode_png(bytes: &[u8]) -> Result<(u32, u32, Vec<u8>), String> {
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().map_err(|e| e.to_string())?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| "the image is too large".to_owned())?;
    let mut buf = vec![0; size];
    let info = reader.next_frame(&mut buf).map_err(|e| e.to_string())?;
    buf.truncate(info.buffer_size());
    let pixels = match info.color_type {
        png::ColorType::Rgb => buf,
        png::ColorType::Rgba => buf
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect(),
        png::ColorType::Grayscale => buf.iter().flat_map(|&g| [g, g, g]).collect(),
        other => return Err(format!("unsupported PNG colour type {other:?}")),
    };
    Ok((info.width, info.height, pixels))
}
