//! mimicd's configuration: a TOML file plus command-line overrides.
//!
//! Every value has a documented default; `mimicd --print-config` prints the
//! effective configuration as TOML, which is also a valid config file. The
//! daemon publishes the same text on `<p>/config`, so its clients (the
//! learner, the recorder, the demo) read a running daemon's settings with
//! [`DaemonConfig::from_toml`] without linking the daemon.
#![deny(missing_docs)]

use std::path::Path;

use mimic_shm_types::Joints;
use serde::{Deserialize, Serialize};

/// Which clock paces the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum ClockKind {
    /// Absolute deadlines on the monotonic clock: sleep, then spin.
    Realtime,
    /// Lock-step simulated time: one period per cycle, as fast as the machine
    /// allows while a motion runs, paced at the nominal rate while idle.
    Virtual,
    /// The arm is the clock (`backend = "udp"` only): each cycle starts when
    /// the arm's next state packet arrives; a state that does not come within
    /// half a period of its expected time counts as lost and the cycle runs
    /// with the last state (`clock::ArmClock`). The arm's period must equal
    /// `1 / rate_hz`: the handshake refuses a mismatch.
    Arm,
}

/// Which backend the setpoints go to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum BackendKind {
    /// The simulated RX90 (`mimic-sim`), in-process.
    Sim,
    /// A real arm controller, or `mimic-hw-emulator`, over the cyclic UDP
    /// protocol (`[udp]` section, flag `--robot`).
    Udp,
}

/// The UDP hardware driver (`backend = "udp"`, see `udp_backend`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UdpConfig {
    /// The arm controller's address, `HOST:PORT` (flag `--robot`); required
    /// with `backend = "udp"`.
    pub robot: Option<String>,
    /// Local address to bind, `IP:PORT`; unset binds any address of the
    /// robot's family on a free port.
    pub bind: Option<String>,
    /// This many control cycles in a row without a fresh state from the arm
    /// (lost or late packets) fault the daemon with `link_lost`. Default 20
    /// (20 ms at 1 kHz, like Franka FCI's limit).
    pub max_lost_states: u32,
    /// Longest wait at start for the arm to answer (`Welcome` and its first
    /// state), milliseconds; the `Hello` is repeated every 100 ms.
    pub handshake_timeout_ms: u64,
    /// Longest a reset waits for the arm, milliseconds: for a new session if
    /// the link was lost, then for the arm to leave its protective stop. The
    /// loop waits with it (the arm is at rest then).
    pub reset_timeout_ms: u64,
}

impl Default for UdpConfig {
    fn default() -> Self {
        UdpConfig {
            robot: None,
            bind: None,
            max_lost_states: 20,
            handshake_timeout_ms: 2000,
            reset_timeout_ms: 500,
        }
    }
}

/// Per-joint motion limits the setpoint stream never exceeds.
///
/// Defaults are conservative: velocities about 40 % of the RX90's quoted
/// maximum joint speeds (356, 356, 296, 409, 480, 1125 deg/s, notes/rx90.md);
/// acceleration and jerk are not published, so they are chosen to reach full
/// speed in 0.3-0.5 s with jerk-limited ramps of about 0.1 s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionLimits {
    /// Velocity bound per joint, rad/s.
    pub vel: Joints,
    /// Acceleration bound per joint, rad/s².
    pub acc: Joints,
    /// Jerk bound per joint, rad/s³.
    pub jerk: Joints,
}

impl Default for MotionLimits {
    fn default() -> Self {
        MotionLimits {
            vel: [2.5, 2.5, 2.0, 2.8, 3.3, 7.8],
            acc: [6.0, 6.0, 6.0, 8.0, 8.0, 15.0],
            jerk: [60.0, 60.0, 60.0, 80.0, 80.0, 150.0],
        }
    }
}

/// Real-time tuning of the `realtime` and `arm` clocks. Each is tried at start; where the
/// system does not permit it the daemon logs one clear line and carries on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct RealtimeConfig {
    /// SCHED_FIFO priority (1-99) for the loop thread; `None` keeps the default.
    pub fifo_priority: Option<i32>,
    /// Pin the loop thread to this CPU.
    pub cpu: Option<usize>,
    /// Lock all memory (mlockall) so that no page fault hits the loop.
    pub lock_memory: bool,
    /// Sleep until this many microseconds before the deadline, then spin
    /// (arm clock: before the state is expected, and as long after it).
    pub spin_us: Option<u64>,
}

/// The whole daemon configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DaemonConfig {
    /// Service-name prefix.
    pub prefix: String,
    /// Control rate, Hz (10-10,000).
    pub rate_hz: f64,
    /// Loop clock.
    pub clock: ClockKind,
    /// Backend.
    pub backend: BackendKind,
    /// Joint motion limits.
    pub limits: MotionLimits,
    /// The simulated arm (geometry, joint ranges, servo, plane, initial pose).
    /// The joint ranges and plane are used for every backend.
    pub sim: mimic_sim::SimConfig,
    /// A goal is finished when the setpoint is at its end at rest and every
    /// measured joint is within this of it, rad.
    pub settle_tolerance_rad: f64,
    /// Longest wait for the measured joints to settle before a following-error
    /// fault, seconds.
    pub settle_timeout_s: f64,
    /// Most commands taken from shared memory in one cycle.
    pub max_commands_per_cycle: usize,
    /// Consecutive missed deadlines that fault the daemon (realtime and arm
    /// clocks).
    pub max_consecutive_misses: u32,
    /// Real-time tuning.
    pub realtime: RealtimeConfig,
    /// The workspace scene at start: table, workspace corners, marker,
    /// obstacles (more can be added at run time through `<prefix>/command`).
    pub scene: mimic_sim::SceneConfig,
    /// The simulated camera (sim backend): intrinsics, pose, distortion, noise,
    /// frame rate, `render` or `fast` mode.
    pub camera: mimic_sim::CameraConfig,
    /// The UDP hardware driver (`backend = "udp"`).
    pub udp: UdpConfig,
}

impl Default for DaemonConfig {
    fn default() -> Self {
        DaemonConfig {
            prefix: mimic_shm_types::services::DEFAULT_PREFIX.to_string(),
            rate_hz: 1000.0,
            clock: ClockKind::Realtime,
            backend: BackendKind::Sim,
            limits: MotionLimits::default(),
            sim: mimic_sim::SimConfig::default(),
            settle_tolerance_rad: 2e-6,
            settle_timeout_s: 2.0,
            max_commands_per_cycle: 4,
            max_consecutive_misses: 50,
            realtime: RealtimeConfig::default(),
            scene: mimic_sim::SceneConfig::default(),
            camera: mimic_sim::CameraConfig::default(),
            udp: UdpConfig::default(),
        }
    }
}

/// What is wrong with a configuration.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read config file {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not valid TOML for this configuration.
    #[error("config file {path} is invalid: {message}")]
    Parse {
        /// The file.
        path: String,
        /// The parser's message (line, column, field).
        message: String,
    },
    /// A value is out of its range.
    #[error("config value `{field}` = {value} is invalid: {expected}")]
    Invalid {
        /// The field.
        field: &'static str,
        /// Its value.
        value: String,
        /// What it must be.
        expected: &'static str,
    },
}

impl DaemonConfig {
    /// Reads a TOML file; missing fields take their defaults.
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_toml(&text).map_err(|e| match e {
            ConfigError::Parse { message, .. } => ConfigError::Parse {
                path: path.display().to_string(),
                message,
            },
            other => other,
        })
    }

    /// Parses TOML text; missing fields take their defaults.
    pub fn from_toml(text: &str) -> Result<Self, ConfigError> {
        let config: DaemonConfig = toml::from_str(text).map_err(|e| ConfigError::Parse {
            path: "<text>".into(),
            message: e.to_string(),
        })?;
        config.validate()?;
        Ok(config)
    }

    /// The configuration as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).unwrap_or_else(|e| format!("# cannot serialise: {e}\n"))
    }

    /// Control period, seconds.
    pub fn period_s(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// Checks every value.
    pub fn validate(&self) -> Result<(), ConfigError> {
        fn invalid(
            field: &'static str,
            value: impl std::fmt::Debug,
            expected: &'static str,
        ) -> ConfigError {
            ConfigError::Invalid {
                field,
                value: format!("{value:?}"),
                expected,
            }
        }
        mimic_shm_types::services::check_prefix(&self.prefix)
            .map_err(|why| invalid("prefix", &self.prefix, why))?;
        if !(10.0..=10_000.0).contains(&self.rate_hz) {
            return Err(invalid("rate_hz", self.rate_hz, "between 10 and 10000 Hz"));
        }
        let positive = |v: &Joints| v.iter().all(|x| x.is_finite() && *x > 0.0);
        if !positive(&self.limits.vel) {
            return Err(invalid(
                "limits.vel",
                self.limits.vel,
                "six finite values > 0 rad/s",
            ));
        }
        if !positive(&self.limits.acc) {
            return Err(invalid(
                "limits.acc",
                self.limits.acc,
                "six finite values > 0 rad/s^2",
            ));
        }
        if !positive(&self.limits.jerk) {
            return Err(invalid(
                "limits.jerk",
                self.limits.jerk,
                "six finite values > 0 rad/s^3",
            ));
        }
        self.sim.validate().map_err(|e| ConfigError::Invalid {
            field: "sim",
            value: e.to_string(),
            expected: "a working arm (see the message)",
        })?;
        self.scene.validate().map_err(|e| ConfigError::Invalid {
            field: "scene",
            value: e.to_string(),
            expected: "a valid scene (see the message)",
        })?;
        self.camera.validate().map_err(|e| ConfigError::Invalid {
            field: "camera",
            value: e.to_string(),
            expected: "a valid camera (see the message)",
        })?;
        if self.camera.rate_hz > self.rate_hz {
            return Err(invalid(
                "camera.rate_hz",
                self.camera.rate_hz,
                "at most the control rate (rate_hz)",
            ));
        }
        if (self.scene.table_z - self.sim.plane.table_z).abs() > 1e-9 {
            return Err(invalid(
                "scene.table_z",
                self.scene.table_z,
                "equal to sim.plane.table_z (one table)",
            ));
        }
        if !(self.settle_tolerance_rad > 0.0 && self.settle_tolerance_rad < 0.1) {
            return Err(invalid(
                "settle_tolerance_rad",
                self.settle_tolerance_rad,
                "in (0, 0.1) rad",
            ));
        }
        if !(self.settle_timeout_s > 0.0 && self.settle_timeout_s <= 60.0) {
            return Err(invalid(
                "settle_timeout_s",
                self.settle_timeout_s,
                "in (0, 60] s",
            ));
        }
        if !(1..=64).contains(&self.max_commands_per_cycle) {
            return Err(invalid(
                "max_commands_per_cycle",
                self.max_commands_per_cycle,
                "1 to 64",
            ));
        }
        if self.max_consecutive_misses == 0 {
            return Err(invalid(
                "max_consecutive_misses",
                self.max_consecutive_misses,
                "at least 1",
            ));
        }
        if let Some(p) = self.realtime.fifo_priority
            && !(1..=99).contains(&p)
        {
            return Err(invalid("realtime.fifo_priority", p, "1 to 99"));
        }
        self.validate_udp()
    }

    fn validate_udp(&self) -> Result<(), ConfigError> {
        let invalid =
            |field: &'static str, value: String, expected: &'static str| ConfigError::Invalid {
                field,
                value,
                expected,
            };
        let udp = &self.udp;
        if !(1..=10_000).contains(&udp.max_lost_states) {
            return Err(invalid(
                "udp.max_lost_states",
                udp.max_lost_states.to_string(),
                "1 to 10000 cycles",
            ));
        }
        for (field, ms) in [
            ("udp.handshake_timeout_ms", udp.handshake_timeout_ms),
            ("udp.reset_timeout_ms", udp.reset_timeout_ms),
        ] {
            if !(1..=60_000).contains(&ms) {
                return Err(invalid(field, ms.to_string(), "1 to 60000 ms"));
            }
        }
        let has_port = |a: &str| {
            a.rsplit_once(':')
                .is_some_and(|(host, port)| !host.is_empty() && port.parse::<u16>().is_ok())
        };
        if let Some(bind) = &udp.bind
            && !has_port(bind)
        {
            return Err(invalid(
                "udp.bind",
                format!("{bind:?}"),
                "an address IP:PORT",
            ));
        }
        if self.backend == BackendKind::Udp {
            match &udp.robot {
                None => {
                    return Err(invalid(
                        "udp.robot",
                        "none".to_owned(),
                        "the arm's address HOST:PORT (flag --robot) with backend = udp",
                    ));
                }
                Some(robot) if !has_port(robot) => {
                    return Err(invalid(
                        "udp.robot",
                        format!("{robot:?}"),
                        "an address HOST:PORT",
                    ));
                }
                Some(_) => {}
            }
            if self.clock == ClockKind::Virtual {
                return Err(invalid(
                    "clock",
                    "virtual".to_owned(),
                    "realtime or arm with backend = udp (the arm streams on wall-clock time)",
                ));
            }
        } else if self.clock == ClockKind::Arm {
            return Err(invalid(
                "clock",
                "arm".to_owned(),
                "realtime or virtual unless backend = udp (only a streaming arm can be the clock)",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_round_trip_through_toml() {
        let c = DaemonConfig::default();
        c.validate().unwrap();
        let back = DaemonConfig::from_toml(&c.to_toml()).unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn the_sim_section_is_validated() {
        let e = DaemonConfig::from_toml(
            "[sim.servo]\nbandwidth_hz = -1.0\ndamping = 1.0\nfollowing_error_limit = 0.25",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("bandwidth_hz"), "{e}");
        let e = DaemonConfig::from_toml("[sim]\ninitial_joints = [0.0, 0.0, 0.0, 0.0, 3.0, 0.0]")
            .unwrap_err()
            .to_string();
        assert!(e.contains("initial joint 4"), "{e}");
    }

    #[test]
    fn partial_files_take_defaults() {
        let c = DaemonConfig::from_toml("rate_hz = 500.0\nclock = \"virtual\"\n").unwrap();
        assert_eq!(c.rate_hz, 500.0);
        assert_eq!(c.clock, ClockKind::Virtual);
        assert_eq!(c.limits, MotionLimits::default());
    }

    #[test]
    fn errors_name_the_field() {
        let e = DaemonConfig::from_toml("rate_hz = 0.5")
            .unwrap_err()
            .to_string();
        assert!(e.contains("rate_hz"), "{e}");
        let e = DaemonConfig::from_toml(
            "[limits]\nvel = [1,1,1,1,1,-1]\nacc=[1,1,1,1,1,1]\njerk=[1,1,1,1,1,1]",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("limits.vel"), "{e}");
        let e = DaemonConfig::from_toml("rate_hz = \"fast\"")
            .unwrap_err()
            .to_string();
        assert!(e.contains("rate_hz"), "{e}");
        let e = DaemonConfig::from_toml("typo_field = 1")
            .unwrap_err()
            .to_string();
        assert!(e.contains("typo_field"), "{e}");
    }

    #[test]
    fn the_udp_backend_needs_a_robot_and_the_realtime_clock() {
        let c = DaemonConfig::from_toml(
            "backend = \"udp\"\n[udp]\nrobot = \"127.0.0.1:30200\"\nmax_lost_states = 5\n",
        )
        .unwrap();
        assert_eq!(c.backend, BackendKind::Udp);
        assert_eq!(c.udp.robot.as_deref(), Some("127.0.0.1:30200"));
        assert_eq!(c.udp.max_lost_states, 5);
        assert_eq!(c.udp.handshake_timeout_ms, 2000);
        assert_eq!(DaemonConfig::from_toml(&c.to_toml()).unwrap(), c);

        let e = DaemonConfig::from_toml("backend = \"udp\"")
            .unwrap_err()
            .to_string();
        assert!(e.contains("udp.robot"), "{e}");
        let e = DaemonConfig::from_toml(
            "backend = \"udp\"\nclock = \"virtual\"\n[udp]\nrobot = \"arm:30200\"",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("clock"), "{e}");
        let c = DaemonConfig::from_toml(
            "backend = \"udp\"\nclock = \"arm\"\nrate_hz = 250.0\n[udp]\nrobot = \"arm:30200\"",
        )
        .unwrap();
        assert_eq!(c.clock, ClockKind::Arm);
        assert_eq!(DaemonConfig::from_toml(&c.to_toml()).unwrap(), c);
        let e = DaemonConfig::from_toml("clock = \"arm\"")
            .unwrap_err()
            .to_string();
        assert!(e.contains("clock") && e.contains("backend = udp"), "{e}");
        let e = DaemonConfig::from_toml("[udp]\nrobot = \"arm\"\nmax_lost_states = 0")
            .unwrap_err()
            .to_string();
        assert!(e.contains("udp.max_lost_states"), "{e}");
        // A robot address needs its port.
        let e = DaemonConfig::from_toml("backend = \"udp\"\n[udp]\nrobot = \"arm\"")
            .unwrap_err()
            .to_string();
        assert!(e.contains("HOST:PORT"), "{e}");
    }
}
