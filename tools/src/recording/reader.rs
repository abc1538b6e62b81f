//! [`Recording`]: a whole recording read back into the wire structs.

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::Path;

use mcap::records::{Metadata, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mimic_shm_types::{CommandRecord, GoalEvent, SceneSample, StateSample};

use super::schema::{self, MESSAGE_ENCODING, SCHEMA_ENCODING, channel_spec};
use super::{
    EndReason, FORMAT_VERSION, METADATA_DAEMON, METADATA_RECORDING, MarkerRecord, PROFILE,
    RecorderCounters, RecordingError, RecordingInfo, TOPIC_CAMERA, TOPIC_COMMANDS,
    TOPIC_GOAL_EVENTS, TOPIC_MARKERS, TOPIC_SCENE, TOPIC_STATE,
};

/// Largest record the reader accepts, bytes: far above any message a recording
/// holds (an 800 x 600 camera image is about 2 MB of JSON).
const MAX_RECORD_BYTES: usize = 256 << 20;

/// Everything a recording holds, decoded.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// The `mimicd` metadata: prefix, configuration, period, contract version.
    pub info: RecordingInfo,
    /// The recorder's counters from the `recording` metadata; `None` if the
    /// file was not finalised by the recorder.
    pub counters: Option<RecorderCounters>,
    /// Every state sample, in file order.
    pub states: Vec<StateSample>,
    /// Every command record, in file order.
    pub commands: Vec<CommandRecord>,
    /// Every goal event, in file order.
    pub events: Vec<GoalEvent>,
    /// Every scene revision, in file order.
    pub scenes: Vec<SceneSample>,
    /// Every marker observation, in file order.
    pub markers: Vec<MarkerRecord>,
    /// Number of camera images.
    pub images: u64,
    /// The PNG bytes of every image with their log times, ns (only filled by
    /// [`Recording::read_with_images`]).
    pub image_pngs: Vec<(u64, Vec<u8>)>,
}

/// A channel as the file declares it.
struct ChannelInfo {
    topic: String,
    /// Index of the next message on this channel.
    next: u64,
}

impl Recording {
    /// Reads the recording at `path`; images are counted, not kept.
    pub fn read(path: &Path) -> Result<Recording, RecordingError> {
        Self::read_file(path, false)
    }

    /// Reads the recording at `path`, keeping every image's PNG bytes.
    pub fn read_with_images(path: &Path) -> Result<Recording, RecordingError> {
        Self::read_file(path, true)
    }

    fn read_file(path: &Path, keep_images: bool) -> Result<Recording, RecordingError> {
        let shown = path.display().to_string();
        let file = File::open(path).map_err(|source| RecordingError::Io {
            what: "cannot open",
            path: shown.clone(),
            source,
        })?;
        Self::read_from(BufReader::with_capacity(1 << 20, file), &shown, keep_images)
    }

    /// Reads a recording from `source`; `name` names it in errors.
    pub fn read_from(
        mut source: impl Read,
        name: &str,
        keep_images: bool,
    ) -> Result<Recording, RecordingError> {
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_validate_chunk_crcs(true)
                .with_validate_data_section_crc(true)
                .with_validate_summary_section_crc(true)
                // A damaged length must not make the reader allocate without bound.
                .with_record_length_limit(MAX_RECORD_BYTES),
        );
        let mut state = ReadState {
            keep_images,
            ..ReadState::default()
        };
        while let Some(event) = reader.next_event() {
            let event = event.map_err(|e| damaged(name, e))?;
            match event {
                LinearReadEvent::ReadRequest(need) => {
                    let buf = reader.insert(need);
                    let n = loop {
                        match source.read(buf) {
                            Ok(n) => break n,
                            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                            Err(source) => {
                                return Err(RecordingError::Io {
                                    what: "cannot read",
                                    path: name.to_owned(),
                                    source,
                                });
                            }
                        }
                    };
                    reader.notify_read(n);
                }
                LinearReadEvent::Record { data, opcode } => {
                    let record = mcap::parse_record(opcode, data).map_err(|e| damaged(name, e))?;
                    state.record(record)?;
                }
            }
        }
        state.finish()
    }
}

fn damaged(name: &str, e: mcap::McapError) -> RecordingError {
    let hint = match e {
        mcap::McapError::UnexpectedEof | mcap::McapError::BadFooter => {
            ": the file ends early (was the recorder killed before it finished?)"
        }
        mcap::McapError::BadMagic => ": this is not an MCAP file",
        _ => "",
    };
    RecordingError::mcap(format!("reading {name}{hint}"), e)
}

#[derive(Default)]
struct ReadState {
    keep_images: bool,
    profile: Option<String>,
    schemas: HashMap<u16, (String, String)>,
    channels: HashMap<u16, ChannelInfo>,
    info: Option<RecordingInfo>,
    counters: Option<RecorderCounters>,
    states: Vec<StateSample>,
    commands: Vec<CommandRecord>,
    events: Vec<GoalEvent>,
    scenes: Vec<SceneSample>,
    markers: Vec<MarkerRecord>,
    images: u64,
    image_pngs: Vec<(u64, Vec<u8>)>,
}

impl ReadState {
    fn record(&mut self, record: Record<'_>) -> Result<(), RecordingError> {
        match record {
            Record::Header(h) => {
                if h.profile != PROFILE {
                    return Err(RecordingError::Metadata {
                        name: METADATA_DAEMON,
                        reason: format!(
                            "the MCAP profile is '{}', not '{PROFILE}': this is not a mimic recording",
                            h.profile
                        ),
                    });
                }
                self.profile = Some(h.profile);
            }
            Record::Schema { header, .. } => {
                self.schemas
                    .insert(header.id, (header.name, header.encoding));
            }
            Record::Channel(c) => {
                if let Some(spec) = channel_spec(&c.topic) {
                    let (schema_name, schema_encoding) =
                        self.schemas.get(&c.schema_id).cloned().unwrap_or_default();
                    let checks = [
                        ("schema", schema_name, spec.schema_name),
                        ("schema encoding", schema_encoding, SCHEMA_ENCODING),
                        (
                            "message encoding",
                            c.message_encoding.clone(),
                            MESSAGE_ENCODING,
                        ),
                    ];
                    for (field, found, expected) in checks {
                        if found != expected {
                            return Err(RecordingError::WrongChannel {
                                topic: c.topic.clone(),
                                field,
                                found,
                                expected,
                            });
                        }
                    }
                }
                // The summary repeats every channel: keep the message count.
                self.channels.entry(c.id).or_insert(ChannelInfo {
                    topic: c.topic,
                    next: 0,
                });
            }
            Record::Message { header, data } => {
                let Some(channel) = self.channels.get_mut(&header.channel_id) else {
                    return Err(RecordingError::Malformed {
                        topic: format!("<unknown id {}>", header.channel_id),
                        index: 0,
                        reason: "the message refers to a channel the file never declared".into(),
                    });
                };
                let index = channel.next;
                channel.next += 1;
                let topic = channel.topic.clone();
                let malformed = |reason: String| RecordingError::Malformed {
                    topic: topic.clone(),
                    index,
                    reason,
                };
                let text = |e: serde_json::Error| malformed(e.to_string());
                match topic.as_str() {
                    TOPIC_STATE => self.states.push(schema::decode_state(&data).map_err(text)?),
                    TOPIC_COMMANDS => self
                        .commands
                        .push(schema::decode_command(&data).map_err(text)?),
                    TOPIC_GOAL_EVENTS => {
                        self.events.push(schema::decode_event(&data).map_err(text)?)
                    }
                    TOPIC_SCENE => self.scenes.push(schema::decode_scene(&data).map_err(text)?),
                    TOPIC_MARKERS => self
                        .markers
                        .push(schema::decode_marker(&data).map_err(text)?),
                    TOPIC_CAMERA => {
                        let png = schema::decode_image(&data).map_err(malformed)?;
                        self.images += 1;
                        if self.keep_images {
                            self.image_pngs.push((header.log_time, png));
                        }
                    }
                    // Channels a later version may add.
                    _ => {}
                }
            }
            Record::Metadata(m) => self.metadata(m)?,
            _ => {}
        }
        Ok(())
    }

    fn metadata(&mut self, m: Metadata) -> Result<(), RecordingError> {
        match m.name.as_str() {
            METADATA_DAEMON => self.info = Some(parse_info(&m)?),
            METADATA_RECORDING => self.counters = Some(parse_counters(&m)?),
            _ => {}
        }
        Ok(())
    }

    fn finish(self) -> Result<Recording, RecordingError> {
        if self.profile.is_none() {
            return Err(RecordingError::Metadata {
                name: METADATA_DAEMON,
                reason: "the file has no MCAP header".into(),
            });
        }
        let info = self.info.ok_or(RecordingError::Metadata {
            name: METADATA_DAEMON,
            reason: "missing: this MCAP file was not written by `mimic record`".into(),
        })?;
        Ok(Recording {
            info,
            counters: self.counters,
            states: self.states,
            commands: self.commands,
            events: self.events,
            scenes: self.scenes,
            markers: self.markers,
            images: self.images,
            image_pngs: self.image_pngs,
        })
    }
}

fn field<'a>(m: &'a Metadata, name: &'static str, key: &str) -> Result<&'a str, RecordingError> {
    m.metadata
        .get(key)
        .map(String::as_str)
        .ok_or_else(|| RecordingError::Metadata {
            name,
            reason: format!("has no '{key}' entry"),
        })
}

fn number<T: std::str::FromStr>(
    m: &Metadata,
    name: &'static str,
    key: &str,
) -> Result<T, RecordingError> {
    let text = field(m, name, key)?;
    text.parse().map_err(|_| RecordingError::Metadata {
        name,
        reason: format!("'{key}' is '{text}', not a number"),
    })
}

fn parse_info(m: &Metadata) -> Result<RecordingInfo, RecordingError> {
    let name = METADATA_DAEMON;
    let format: u32 = number(m, name, "format_version")?;
    if format > FORMAT_VERSION {
        return Err(RecordingError::Metadata {
            name,
            reason: format!(
                "format version {format} is newer than this mimic reads ({FORMAT_VERSION}): update mimic"
            ),
        });
    }
    Ok(RecordingInfo {
        prefix: field(m, name, "prefix")?.to_owned(),
        config_toml: field(m, name, "config")?.to_owned(),
        period_s: number(m, name, "period_s")?,
        contract_version: number(m, name, "contract_version")?,
    })
}

fn parse_counters(m: &Metadata) -> Result<RecorderCounters, RecordingError> {
    let name = METADATA_RECORDING;
    let ended = field(m, name, "ended_by")?;
    Ok(RecorderCounters {
        lost_states: number(m, name, "lost_states")?,
        lost_frames: number(m, name, "lost_frames")?,
        dropped: number(m, name, "dropped")?,
        dropped_images: number(m, name, "dropped_images")?,
        ended_by: EndReason::from_name(ended).ok_or_else(|| RecordingError::Metadata {
            name,
            reason: format!("unknown ended_by '{ended}'"),
        })?,
    })
}

#[cfg(test)]
mod tests {
    use super::super::{RecordingWriter, encode_png};
    use super::*;
    use crate::testutil::TempPath;
    use mimic_shm_types::Rejection;
    use mimic_shm_types::command::CommandReply;
    use mimic_shm_types::{
        AbortReason, CommandKind, CommandRequest, FaultCode, GoalEventKind, GoalSpace, Header,
        Mode, Obstacle, RejectReason,
    };

    fn state(cycle: u64) -> StateSample {
        let mut s = StateSample::zeroed();
        s.cycle = cycle;
        s.period_s = 0.001;
        s.time_s = cycle as f64 * 0.001;
        s.mode = Mode::Moving.code();
        s.goal_id = 7;
        let c = cycle as f64;
        s.joints = [
            0.1 + 0.2,
            -0.0,
            1e-310,
            c.sin(),
            c.cos(),
            f64::MIN_POSITIVE / 7.0,
        ];
        s.joint_vel = [1.0 / 3.0, 2.0 / 3.0, -1e300, 5e-324, 0.0, c * 1e-9];
        s.setpoint = s.joints.map(|v| v * 1.000_000_1);
        s.setpoint_vel = [
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            -f64::NAN,
            0.0,
            1.0,
        ];
        s.setpoint_acc = [
            f64::from_bits(0x7ff0_0000_0000_0001),
            0.5,
            0.25,
            0.125,
            0.0625,
            2.0,
        ];
        s.ee = [0.6 + c * 1e-6, -0.1, 0.3];
        s.limits.pos_min = [-2.79, -2.4, -2.49, -4.71, -1.83, -4.71];
        s.limits.pos_max = [2.79, 2.4, 2.49, 4.71, 2.09, 4.71];
        s.limits.vel = [2.5, 2.5, 2.0, 2.8, 3.3, 7.8];
        s.limits.acc = [6.0, 6.0, 6.0, 8.0, 8.0, 15.0];
        s.limits.jerk = [60.0, 60.0, 60.0, 80.0, 80.0, 150.0];
        s.deadline_misses = 3;
        s.compute_ns = 1234;
        s.fault = FaultCode::None.code();
        s.fault_joint = if cycle.is_multiple_of(2) { u32::MAX } else { 4 };
        s.backend = 2;
        // A udp link, every field distinct, counters beyond 2^53.
        s.link = mimic_shm_types::LinkSample {
            received: cycle,
            lost: cycle / 100,
            late: cycle / 50,
            corrupt: 1,
            duplicated: 2,
            out_of_order: 3,
            refused: 4,
            send_errors: u64::MAX - cycle,
            state: mimic_shm_types::LinkState::Up.code(),
            session: 0xDEAD_BEEF,
            arm_status: mimic_shm_types::udp::STATUS_ENABLED,
            arm_fault: 0,
            arm_missed_replies: 1,
            echo_lag: 2,
        };
        s
    }

    fn commands() -> Vec<CommandRecord> {
        let mv = CommandRequest::plane_move(0x1234_5678_0000_0001, 2.0, &[[0.6, 0.1], [0.7, -0.1]])
            .unwrap()
            .at(1500);
        let mut bad = CommandRequest::new(CommandKind::Move, u64::MAX);
        bad.header.magic = 0xdead_beef;
        bad.reserved = 9;
        bad.goal.count = 300;
        bad.goal.points[255] = [f64::NAN, 0.0, 0.0, 0.0, 0.0, -0.0];
        let dct = CommandRequest::dct_move(
            5,
            GoalSpace::Joint,
            1.5,
            20,
            &[&[0.1, 0.2], &[0.3], &[0.0], &[0.0], &[0.0], &[1e-17]],
        )
        .unwrap();
        let add = CommandRequest::add_obstacle(6, 0.65, -0.05, 0.04, 0.3).unwrap();
        let remove = CommandRequest::remove_obstacle(7, 1);
        let reqs = [
            mv,
            bad,
            dct,
            add,
            remove,
            CommandRequest::new(CommandKind::Estop, 8),
        ];
        reqs.iter()
            .enumerate()
            .map(|(i, q)| CommandRecord {
                header: Header::CURRENT,
                sequence: i as u64,
                reply: if i == 1 {
                    CommandReply::rejected(
                        q.request_id,
                        Rejection::at(RejectReason::BadMagic, 3),
                        1001,
                    )
                } else {
                    CommandReply::accepted(q.request_id, i as u64 + 10, 1000 + i as u64)
                },
                request: *q,
            })
            .collect()
    }

    fn event(cycle: u64, kind: GoalEventKind, reason: AbortReason) -> GoalEvent {
        GoalEvent {
            header: Header::CURRENT,
            kind: kind.code(),
            reason: reason.code(),
            goal_id: 7,
            request_id: 99,
            cycle,
            time_s: cycle as f64 * 0.001,
            joints: [0.1, 0.2, 0.3, 0.4, 0.5, 0.1 + 0.2],
            ee: [0.6, 0.0, 0.3],
        }
    }

    fn scene(revision: u64) -> SceneSample {
        let mut s = SceneSample::empty();
        s.revision = revision;
        s.cycle = 1000 + revision;
        s.table_z = 0.0;
        s.workspace = [[0.4, -0.3], [0.8, -0.3], [0.8, 0.3], [0.4, 0.3]];
        s.marker_radius = 0.02;
        s.marker_offset = 0.05;
        s.count = 2;
        s.obstacles[0] = Obstacle {
            id: 1,
            x: 0.65,
            y: -0.05,
            radius: 0.04,
            height: 0.3,
        };
        s.obstacles[1] = Obstacle {
            id: 2,
            x: 0.5,
            y: 0.1 + 0.2,
            radius: 0.01,
            height: 0.1,
        };
        s
    }

    fn marker(frame: u64, found: bool) -> MarkerRecord {
        MarkerRecord {
            frame,
            cycle: frame * 40,
            time_s: frame as f64 * 0.04,
            found,
            u: found.then_some(400.0 + 0.1 + 0.2),
            v: found.then_some(300.5),
            status: if found { "found" } else { "occluded" }.into(),
            pixels: if frame.is_multiple_of(2) {
                Some(321)
            } else {
                None
            },
            width: 800,
            height: 600,
            scene_revision: 1,
        }
    }

    fn info() -> RecordingInfo {
        RecordingInfo::new(
            "test-prefix",
            "rate_hz = 1000.0\n[limits]\nvel = [1, 2]\n",
            0.001,
        )
    }

    #[test]
    fn everything_round_trips_bit_exactly() {
        let path = TempPath::new("roundtrip");
        let states: Vec<StateSample> = (100..1100).map(state).collect();
        let commands = commands();
        let events = vec![
            event(1000, GoalEventKind::Started, AbortReason::None),
            event(1500, GoalEventKind::Aborted, AbortReason::Preempted),
            GoalEvent {
                kind: 99,
                ..event(1600, GoalEventKind::Finished, AbortReason::None)
            },
        ];
        let scenes = vec![scene(1), scene(2)];
        let markers = vec![marker(0, true), marker(1, false), marker(2, true)];
        let pixels: Vec<u8> = (0..4 * 3 * 3).map(|i| (i * 7) as u8).collect();
        let png = encode_png(4, 3, 12, &pixels).unwrap();

        let mut w = RecordingWriter::create(&path.0, &info()).unwrap();
        for s in &scenes {
            w.write_scene(s).unwrap();
        }
        for s in &states {
            w.write_state(s).unwrap();
        }
        for c in &commands {
            w.write_command(c).unwrap();
        }
        for e in &events {
            w.write_event(e).unwrap();
        }
        for m in &markers {
            w.write_marker(m).unwrap();
        }
        w.write_png(40, &png).unwrap();
        let counters = RecorderCounters {
            lost_states: 3,
            lost_frames: 1,
            dropped: 0,
            dropped_images: 2,
            ended_by: EndReason::Interrupted,
        };
        let summary = w.finish(&counters).unwrap();
        assert_eq!(summary.states, 1000);
        assert_eq!(summary.first_cycle, Some(100));
        assert_eq!(summary.last_cycle, Some(1099));

        let r = Recording::read_with_images(&path.0).unwrap();
        assert_eq!(r.info, info());
        assert_eq!(r.counters, Some(counters));
        assert_eq!(r.states.len(), states.len());
        for (a, b) in r.states.iter().zip(&states) {
            // `==` treats NaN as unequal to itself: compare the bits.
            assert_eq!(state_bits(a), state_bits(b), "cycle {}", b.cycle);
        }
        for (a, b) in r.commands.iter().zip(&commands) {
            assert_eq!(bytes_of(a), bytes_of(b), "sequence {}", b.sequence);
        }
        assert_eq!(r.commands.len(), commands.len());
        assert_eq!(r.events, events);
        assert_eq!(r.scenes, scenes);
        assert_eq!(r.markers, markers);
        assert_eq!(r.images, 1);
        assert_eq!(r.image_pngs, vec![(40_000_000, png)]);
        // Without NaN, plain `==` holds.
        let plain: Vec<StateSample> = states
            .iter()
            .map(|s| StateSample {
                setpoint_vel: [0.0; 6],
                setpoint_acc: [0.5; 6],
                ..*s
            })
            .collect();
        let path2 = TempPath::new("plain");
        let mut w = RecordingWriter::create(&path2.0, &info()).unwrap();
        for s in &plain {
            w.write_state(s).unwrap();
        }
        w.finish(&RecorderCounters::clean(EndReason::Duration))
            .unwrap();
        assert_eq!(Recording::read(&path2.0).unwrap().states, plain);
    }

    /// The raw bytes of a plain-old-data wire struct.
    fn bytes_of<T: Copy>(v: &T) -> Vec<u8> {
        // SAFETY: the wire structs are `#[repr(C)]` without padding (asserted
        // in mimic-shm-types), so every byte is initialised.
        unsafe {
            std::slice::from_raw_parts((v as *const T).cast::<u8>(), std::mem::size_of::<T>())
                .to_vec()
        }
    }

    fn state_bits(s: &StateSample) -> Vec<u8> {
        bytes_of(s)
    }

    #[test]
    fn a_writer_dropped_without_finish_reads_as_not_finalised() {
        let path = TempPath::new("unfinished");
        {
            let mut w = RecordingWriter::create(&path.0, &info()).unwrap();
            w.write_state(&state(5)).unwrap();
        }
        let r = Recording::read(&path.0).unwrap();
        assert_eq!(r.counters, None);
        assert_eq!(r.states.len(), 1);
    }

    fn write_small(path: &Path) {
        let mut w = RecordingWriter::create(path, &info()).unwrap();
        for c in 0..50 {
            w.write_state(&state(c)).unwrap();
        }
        w.finish(&RecorderCounters::clean(EndReason::Duration))
            .unwrap();
    }

    #[test]
    fn a_truncated_file_is_an_error_that_says_so() {
        let path = TempPath::new("truncated");
        write_small(&path.0);
        let bytes = std::fs::read(&path.0).unwrap();
        let cut = &bytes[..bytes.len() / 2];
        let err = Recording::read_from(cut, "cut.mcap", false).unwrap_err();
        let text = err.to_string();
        assert!(
            text.contains("cut.mcap") && text.contains("ends early"),
            "{text}"
        );
    }

    #[test]
    fn a_flipped_byte_is_caught() {
        let path = TempPath::new("flipped");
        write_small(&path.0);
        let mut bytes = std::fs::read(&path.0).unwrap();
        // Somewhere in the middle of the (compressed) chunk of states.
        let at = bytes.len() / 3;
        bytes[at] ^= 0x40;
        assert!(Recording::read_from(bytes.as_slice(), "x", false).is_err());
        assert!(Recording::read_from(&b"not an mcap file at all"[..], "x", false).is_err());
    }

    /// Writes an MCAP with the mimic channels by hand, one bad message.
    fn hand_made(topic: &str, payloads: &[&str]) -> Vec<u8> {
        let mut out = std::io::Cursor::new(Vec::new());
        {
            let mut w = mcap::WriteOptions::new()
                .profile(PROFILE)
                .create(&mut out)
                .unwrap();
            let mut meta = std::collections::BTreeMap::new();
            for (k, v) in [
                ("config", ""),
                ("prefix", "p"),
                ("period_s", "0.001"),
                ("contract_version", "2"),
                ("format_version", "1"),
            ] {
                meta.insert(k.to_owned(), v.to_owned());
            }
            w.write_metadata(&Metadata {
                name: METADATA_DAEMON.into(),
                metadata: meta,
            })
            .unwrap();
            let spec = channel_spec(topic).unwrap();
            let schema = w
                .add_schema(spec.schema_name, SCHEMA_ENCODING, b"{}")
                .unwrap();
            let ch = w
                .add_channel(schema, topic, MESSAGE_ENCODING, &Default::default())
                .unwrap();
            for (i, p) in payloads.iter().enumerate() {
                w.write_to_known_channel(
                    &mcap::records::MessageHeader {
                        channel_id: ch,
                        sequence: i as u32,
                        log_time: i as u64,
                        publish_time: i as u64,
                    },
                    p.as_bytes(),
                )
                .unwrap();
            }
            w.finish().unwrap();
        }
        out.into_inner()
    }

    #[test]
    fn a_malformed_message_names_its_channel_and_index() {
        let mut good = Vec::new();
        schema::encode_state(&state(1), &mut good).unwrap();
        let good = String::from_utf8(good).unwrap();
        let missing = good.replace("\"joints\"", "\"joints_typo\"");
        let bytes = hand_made(TOPIC_STATE, &[&good, &good, &missing]);
        let err = Recording::read_from(bytes.as_slice(), "x", false).unwrap_err();
        let text = err.to_string();
        assert!(
            text.contains("message 2 on channel /mimic/state") && text.contains("joints"),
            "{text}"
        );
        let bytes = hand_made(TOPIC_MARKERS, &["{\"frame\": 1}"]);
        let text = Recording::read_from(bytes.as_slice(), "x", false)
            .unwrap_err()
            .to_string();
        assert!(
            text.contains("message 0 on channel /mimic/markers"),
            "{text}"
        );
        let bytes = hand_made(
            TOPIC_CAMERA,
            &[
                "{\"timestamp\":{\"sec\":0,\"nsec\":0},\"frame_id\":\"c\",\"data\":\"!!\",\"format\":\"png\"}",
            ],
        );
        let text = Recording::read_from(bytes.as_slice(), "x", false)
            .unwrap_err()
            .to_string();
        assert!(
            text.contains("/mimic/camera") && text.contains("base64"),
            "{text}"
        );
    }

    #[test]
    fn a_wrong_schema_is_refused() {
        let mut out = std::io::Cursor::new(Vec::new());
        {
            let mut w = mcap::WriteOptions::new()
                .profile(PROFILE)
                .create(&mut out)
                .unwrap();
            let schema = w.add_schema("other.Type", "protobuf", b"x").unwrap();
            w.add_channel(schema, TOPIC_STATE, "protobuf", &Default::default())
                .unwrap();
            w.finish().unwrap();
        }
        let text = Recording::read_from(out.into_inner().as_slice(), "x", false)
            .unwrap_err()
            .to_string();
        assert!(
            text.contains("/mimic/state") && text.contains("other.Type"),
            "{text}"
        );
    }

    #[test]
    fn a_foreign_mcap_is_not_a_recording() {
        let mut out = std::io::Cursor::new(Vec::new());
        {
            let mut w = mcap::WriteOptions::new()
                .profile("ros2")
                .create(&mut out)
                .unwrap();
            w.finish().unwrap();
        }
        let text = Recording::read_from(out.into_inner().as_slice(), "x", false)
            .unwrap_err()
            .to_string();
        assert!(text.contains("not a mimic recording"), "{text}");
    }

    #[test]
    fn png_round_trips_with_padding() {
        let (w, h, stride) = (5u32, 4u32, 17usize);
        let data: Vec<u8> = (0..stride * h as usize)
            .map(|i| (i * 31 % 251) as u8)
            .collect();
        let png = encode_png(w, h, stride, &data).unwrap();
        let (w2, h2, pixels) = super::super::decode_png(&png).unwrap();
        assert_eq!((w2, h2), (w, h));
        for row in 0..h as usize {
            assert_eq!(
                &pixels[row * 15..row * 15 + 15],
                &data[row * stride..row * stride + 15]
            );
        }
        assert!(encode_png(5, 4, 14, &data).is_err());
        assert!(encode_png(5, 4, 17, &data[..20]).is_err());
    }
}
