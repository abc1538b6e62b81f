//! The command line: every subcommand, flag and value parser of `mimic`.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};
use mimic_shm_types::NUM_JOINTS;

/// Exit codes, shared by every subcommand.
pub const EXIT_CODES: &str = "\
Exit codes:
  0  success (a command was accepted, a motion finished, a watch ended)
  1  error: no mimicd on the prefix, bad arguments, IPC failure, timeout;
     `replay --verify`: the replay diverged from the recording
  2  the daemon (or the client-side check of the request) rejected the command
  3  the motion was aborted (stop, estop, fault, preemption, shutdown)
  4  `record`: the recording lost data (state samples, camera frames)";

/// mimic: the operator CLI of the mimic robot controller.
///
/// Talks to a running `mimicd` through iceoryx2 shared memory (`status`,
/// `watch`, `move`, `stop`, `estop`, `reset`, `record`, `track`, `camera`,
/// `scene`), works on recordings (`replay`, `plot`), or starts a daemon of
/// its own (`demo`).
#[derive(Debug, Parser)]
#[command(name = "mimic", version, after_help = EXIT_CODES)]
pub struct Cli {
    /// Service-name prefix of the daemon [default: mimic; demo: demo-PID].
    #[arg(long, global = true, value_name = "P")]
    pub prefix: Option<String>,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

impl Cli {
    /// The prefix to talk to: `--prefix`, or the default `mimic`.
    pub fn prefix(&self) -> &str {
        self.prefix
            .as_deref()
            .unwrap_or(mimic_shm_types::services::DEFAULT_PREFIX)
    }
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print the daemon's current state (mode, backend, link, joints, end effector, fault, limits).
    ///
    /// --json prints one object: mode ("idle", "moving", "stopping",
    /// "estopped", "faulted"), cycle, time_s, period_s, goal_id (null before
    /// the first goal), joints, joint_vel, setpoint, setpoint_vel (radians,
    /// rad/s), ee [x, y, z] (metres), fault (null or a name such as
    /// "following_error"), fault_joint (null or 0-based index),
    /// deadline_misses, compute_ns, limits {pos_min, pos_max, vel, acc, jerk},
    /// backend ("sim", "udp"), prefix, and link: null for the sim; for the
    /// udp backend {state ("up", "down"), session, received, lost, lost_pct,
    /// late, late_pct (percent of cycles), rejected (corrupt + duplicated +
    /// out_of_order + refused, each also given), send_errors, echo_lag,
    /// arm_status (names of the arm's status bits), arm_status_bits,
    /// arm_fault (null or a name such as "watchdog"), arm_missed_replies}.
    #[command(after_help = EXIT_CODES)]
    Status(StatusArgs),
    /// Print one line per control cycle from the state stream
    ///
    /// Every sample the daemon published is either printed or reported as
    /// missing: when the cycle numbers jump (this reader was slower than the
    /// daemon and its buffer of 1024 samples overflowed), a line says how many
    /// samples were lost instead of hiding the gap:
    ///
    ///   text:  "... K samples missed after cycle A (this reader fell behind) ..."
    ///
    ///   JSON:  {"gap": {"after_cycle": A, "missed": K}}
    ///
    /// JSON sample lines hold cycle, time_s, mode, goal_id, joints and
    /// setpoint (radians), ee [x, y, z] (metres), fault and link (null for
    /// the sim; for udp {state, received, lost, late, rejected, arm_status,
    /// arm_fault}, which text lines end with too). Gap lines do not
    /// count towards --count. Ends after --count samples, on Ctrl-C (SIGINT)
    /// or when stdout is closed (e.g. `| head`), with exit 0; exit 1 if the
    /// daemon goes away.
    #[command(verbatim_doc_comment, after_help = EXIT_CODES)]
    Watch(WatchArgs),
    /// Start a motion: through plane points (--xy, --via) or to a joint pose (--joints).
    ///
    /// Plane move: the gripper moves in the end-effector plane (tool pointing
    /// down at the daemon's configured height). The waypoints are the --via
    /// points in the order given, then the --xy point, which is always the
    /// final point; x, y in metres, robot base frame. Joint move: six angles in
    /// radians.
    ///
    /// Without --wait: exit 0 when the daemon accepted the goal, 2 when it
    /// rejected it. With --wait: exit 0 when the motion finished, 2 when it
    /// was rejected, 3 when it was aborted.
    ///
    /// --json prints one object: goal_id (null if rejected), result
    /// ("finished", "aborted", "rejected", or "accepted" without --wait),
    /// reason (null, a reject reason such as "unreachable", or an abort reason
    /// such as "stopped"), reason_text (a sentence, or null), index (offending
    /// waypoint or joint of a rejection, or null), final_ee [x, y, z] and
    /// final_joints (from the goal event; the latest state when rejected or
    /// not waited for), cycle.
    #[command(after_help = EXIT_CODES)]
    Move(MoveArgs),
    /// Brake the arm to rest within its limits; aborts the running goal.
    #[command(after_help = EXIT_CODES)]
    Stop(SimpleArgs),
    /// Emergency stop: fastest stop within the limits, then reject motion until reset.
    #[command(after_help = EXIT_CODES)]
    Estop(SimpleArgs),
    /// Leave estopped or faulted (the arm must be at rest).
    #[command(after_help = EXIT_CODES)]
    Reset(SimpleArgs),
    /// The learning demo: a simulated robot learns a human movement through its camera
    ///
    /// One command, nothing to set up (Al-Zubi & Sommer 2007, §3):
    ///
    /// 1. starts its own `mimicd --backend sim --clock virtual` on a fresh
    ///    prefix (demo-PID unless --prefix is given): the `mimicd` binary next
    ///    to this executable if there is one (or --daemon-bin), otherwise the
    ///    same control loop in-process;
    /// 2. trains the human model on SYNTHETIC obstacle-avoidance demonstrations
    ///    (50 table movements around obstacles, "filmed" by the daemon's own
    ///    camera configuration), in image pixels;
    /// 3. draws --constraints scenes (default 8) from --seed, the kind the
    ///    evaluation measures: start and end anywhere in the workspace, at
    ///    least 0.22 m apart, an obstacle of radius 20-50 mm across the line
    ///    on either side;
    /// 4. runs continual transfer online through the daemon over them: the
    ///    robot calibrates on the 4 workspace corners, then for each scene
    ///    tries trajectories until what its camera sees matches the human
    ///    path and clears the obstacle, remembering every solution for the
    ///    next one;
    /// 5. runs the paper's tree Q-learning offline (in-process simulator, same
    ///    camera and scene) on the first scene of the same set, for its Q-tree;
    /// 6. prints one line per constraint while it runs (stderr), then the table
    ///    (scene, trials, reward, Hausdorff distance, clearance, solved; and
    ///    per scene where its search started and the simulator's truth of its
    ///    best trial: start and end errors, clearance, Hausdorff, solved) and
    ///    the summary, writes the figures and the robot model to --out, and
    ///    shuts the daemon down (also on errors and Ctrl-C).
    ///
    /// Files in --out (default `mimic-demo-out` in the current directory,
    /// created if missing): transfer-constraints.png (per constraint the human
    /// and the robot's observed path in the image, like the paper's
    /// Fig. 23-25), human-vs-robot.png (all constraints overlaid), q-tree.png
    /// (the paper learner's Q-tree on the first two DCT coefficients, like
    /// Fig. 22), robot-model.json (the robot's learned DCS).
    ///
    /// --json prints one object: the transfer report (`constraints`,
    /// `summary`) plus `human`, `scenes`, `paper_offline`, `daemon`, `files`,
    /// `wall_s`. Exit code 1 also when a constraint stays unsolved, by the
    /// robot's test or by the truth (the report is printed).
    #[command(verbatim_doc_comment, after_help = EXIT_CODES)]
    Demo(DemoArgs),
    /// Record a running daemon to an MCAP file, without losing a cycle
    ///
    /// Records every state sample, handled command and goal event from the
    /// daemon's journal, every scene revision, and for every camera frame the
    /// marker observation (with --images also the frame as PNG), plus the
    /// daemon's configuration. The file opens in Foxglove and other MCAP
    /// viewers (JSON messages with JSON Schemas); `mimic replay --verify` and
    /// `mimic plot` read it.
    ///
    /// Ends after --seconds of CONTROL time (cycles, not wall time), on Ctrl-C
    /// (SIGINT) or when the daemon goes away; the file is always finalised.
    ///
    /// Data loss is never silent: a gap in the state cycle numbers (under the
    /// real-time clock the daemon does not wait for a slow recorder), a jump in
    /// the camera frame numbers, or a message the recorder had to drop because
    /// its disk writer fell behind is reported on stderr as it happens, summed
    /// up at the end, stored in the file's `recording` metadata, and makes the
    /// exit code 4.
    ///
    /// --json prints one object at the end: path, cycles (last - first + 1),
    /// first_cycle, last_cycle, states, commands, events, scenes, markers,
    /// images, lost_states, lost_frames, dropped (messages the recorder
    /// dropped), dropped_images, ended_by ("duration", "interrupted",
    /// "daemon_gone").
    #[command(verbatim_doc_comment, after_help = EXIT_CODES)]
    Record(RecordArgs),
    /// Check a recording: re-run its commands through the controller and compare
    ///
    /// With --verify, runs the recorded commands at their recorded cycles
    /// through mimicd's controller with the recorded configuration (the
    /// simulated backend, the virtual clock, in this process) and compares
    /// every setpoint bit for bit with the recording. Exit 0 when identical;
    /// exit 1 naming the first divergent cycle and joint, with the recorded
    /// and replayed values in decimal and as hex bits.
    ///
    /// Without --verify, prints what the recording holds.
    ///
    /// --json prints one object: path, verified (false without --verify),
    /// identical, start_cycle, cycles_compared, commands_replayed, divergence
    /// (null, or {cycle, joint, what, recorded, replayed, recorded_bits,
    /// replayed_bits}), and the recording's counts (states, commands, events,
    /// markers, images, first_cycle, last_cycle, lost_states, lost_frames).
    #[command(verbatim_doc_comment, after_help = EXIT_CODES)]
    Replay(ReplayArgs),
    /// Draw a recording: end-effector path, marker path in the image, joints over time
    ///
    /// One figure, three panels: (a) the end-effector path on the table (x, y
    /// metres, equal aspect) with the workspace quadrilateral and the
    /// obstacles; (b) the marker path in image coordinates (u right, v down,
    /// pixels) inside the image bounds, frames where the marker was not found
    /// counted in the legend; (c) the six measured joint positions (rad) and
    /// velocities (rad/s) over control time (s). PNG or SVG by the extension
    /// of --out.
    #[command(verbatim_doc_comment, after_help = EXIT_CODES)]
    Plot(PlotArgs),
    /// The daemon's camera: save a frame.
    #[command(after_help = EXIT_CODES)]
    Camera(CameraArgs),
    /// Print where the marker is in each camera frame, one line per frame
    ///
    /// Image frames go through the marker tracker of mimic-learner (hue
    /// threshold, largest component, centroid); fast-mode (point) frames carry
    /// the projected marker point, which is printed as it is.
    ///
    ///   text:  frame F  cycle C  t T s  found  u U  v V px  (status)
    ///
    ///   JSON:  {"frame", "cycle", "time_s", "found", "u", "v", "status", "pixels"}
    ///
    /// u is to the right, v down, in pixels; not found: found false, u and v
    /// null. pixels is the marker's pixel count (null for point frames).
    /// status: "found", "not_found", "too_small", "too_large",
    /// "touches_border", "ambiguous" (images); "visible", "behind_camera",
    /// "out_of_view", "occluded" (point frames). Ends after --count frames, on
    /// Ctrl-C or when stdout is closed, with exit 0; exit 1 if the daemon goes
    /// away.
    #[command(verbatim_doc_comment, after_help = EXIT_CODES)]
    Track(TrackArgs),
    /// The workspace scene: list, add and remove obstacles.
    #[command(after_help = EXIT_CODES)]
    Scene(SceneArgs),
}

/// Flags of `status`.
#[derive(Debug, Args)]
pub struct StatusArgs {
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Flags of `watch`.
#[derive(Debug, Args)]
pub struct WatchArgs {
    /// Print JSON lines (one object per sample) instead of text.
    #[arg(long)]
    pub json: bool,
    /// Stop after this many samples.
    #[arg(long, value_name = "N")]
    pub count: Option<u64>,
}

/// Flags of `move`.
#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("target").required(true).args(["xy", "joints"])))]
pub struct MoveArgs {
    /// Final plane point X,Y (metres).
    #[arg(long, value_name = "X,Y", value_parser = parse_xy, allow_hyphen_values = true)]
    pub xy: Option<[f64; 2]>,
    /// Plane point X,Y passed before the final one; repeat for more, in order.
    #[arg(
        long,
        value_name = "X,Y",
        value_parser = parse_xy,
        allow_hyphen_values = true,
        requires = "xy"
    )]
    pub via: Vec<[f64; 2]>,
    /// Joint target J1,...,J6 (radians).
    #[arg(
        long,
        value_name = "J1,...,J6",
        value_parser = parse_joints,
        allow_hyphen_values = true,
        conflicts_with_all = ["xy", "via"]
    )]
    pub joints: Option<[f64; NUM_JOINTS]>,
    /// Duration of the whole motion, seconds (the daemon takes longer if the
    /// joint limits require it).
    #[arg(
        long,
        value_name = "S",
        default_value_t = 2.0,
        allow_hyphen_values = true
    )]
    pub duration: f64,
    /// Wait until the motion finished or was aborted.
    #[arg(long)]
    pub wait: bool,
    /// Longest wait with --wait, seconds [default: 2 x duration + 60].
    #[arg(long, value_name = "S", requires = "wait", value_parser = parse_seconds)]
    pub timeout: Option<f64>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Flags of `stop`, `estop` and `reset`.
#[derive(Debug, Args)]
pub struct SimpleArgs {
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Flags of `demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Directory for the figures and the robot model (created if missing).
    #[arg(long, value_name = "DIR", default_value = "mimic-demo-out")]
    pub out: PathBuf,
    /// Scenes to learn, in order (drawn from --seed).
    #[arg(long, value_name = "K", default_value_t = 8,
          value_parser = clap::value_parser!(u16).range(1..=40))]
    pub constraints: u16,
    /// Seed of the scenes and of the learners' random choices.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub seed: u64,
    /// Print one JSON object with the results instead of the text report.
    #[arg(long)]
    pub json: bool,
    /// The mimicd binary to start [default: mimicd next to this executable].
    #[arg(long, value_name = "PATH", conflicts_with = "in_process")]
    pub daemon_bin: Option<PathBuf>,
    /// Run the control loop in this process even if a mimicd binary exists.
    #[arg(long)]
    pub in_process: bool,
}

/// Flags of `record`.
#[derive(Debug, Args)]
pub struct RecordArgs {
    /// The MCAP file to write (replaced if it exists).
    #[arg(long, value_name = "FILE.mcap")]
    pub out: PathBuf,
    /// Stop after this much control time, seconds [default: until Ctrl-C or
    /// the daemon goes away].
    #[arg(long, value_name = "S", value_parser = parse_seconds)]
    pub seconds: Option<f64>,
    /// Store every camera frame as a PNG image too (big: about 1 MB a frame).
    #[arg(long)]
    pub images: bool,
    /// Print the final summary as one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Flags of `replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The recording.
    #[arg(value_name = "FILE.mcap")]
    pub file: PathBuf,
    /// Re-run the recorded commands and compare every setpoint with the recording.
    #[arg(long)]
    pub verify: bool,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Flags of `plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// The recording.
    #[arg(value_name = "FILE.mcap")]
    pub file: PathBuf,
    /// The figure to write: .png or .svg.
    #[arg(long, value_name = "FILE.png|svg")]
    pub out: PathBuf,
    /// Width, pixels.
    #[arg(long, value_name = "W", default_value_t = mimic_tools::plot::DEFAULT_SIZE.0,
          value_parser = clap::value_parser!(u32).range(300..=10_000))]
    pub width: u32,
    /// Height, pixels.
    #[arg(long, value_name = "H", default_value_t = mimic_tools::plot::DEFAULT_SIZE.1,
          value_parser = clap::value_parser!(u32).range(300..=10_000))]
    pub height: u32,
}

/// `camera` and its subcommands.
#[derive(Debug, Args)]
pub struct CameraArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: CameraCommand,
}

/// The subcommands of `camera`.
#[derive(Debug, Subcommand)]
pub enum CameraCommand {
    /// Wait for the next camera frame and save it as PNG.
    ///
    /// Needs image frames: a daemon whose camera runs in the fast (point)
    /// mode publishes no pixels; start it with camera.mode = "render".
    #[command(after_help = EXIT_CODES)]
    Snapshot(SnapshotArgs),
}

/// Flags of `camera snapshot`.
#[derive(Debug, Args)]
pub struct SnapshotArgs {
    /// The PNG file to write.
    #[arg(long, value_name = "FILE.png")]
    pub out: PathBuf,
    /// Longest wait for a frame, seconds.
    #[arg(long, value_name = "S", default_value_t = 5.0, value_parser = parse_seconds)]
    pub timeout: f64,
}

/// Flags of `track`.
#[derive(Debug, Args)]
pub struct TrackArgs {
    /// Print JSON lines (one object per frame) instead of text.
    #[arg(long)]
    pub json: bool,
    /// Stop after this many frames.
    #[arg(long, value_name = "N")]
    pub count: Option<u64>,
}

/// `scene` and its subcommands.
#[derive(Debug, Args)]
pub struct SceneArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: SceneCommand,
}

/// The subcommands of `scene`.
#[derive(Debug, Subcommand)]
pub enum SceneCommand {
    /// List the obstacles, the workspace corners and the scene revision.
    ///
    /// --json prints one object: revision, cycle, table_z, workspace [[x, y]
    /// x 4] (metres), marker_radius, marker_offset, obstacles [{id, x, y,
    /// radius, height}] (metres).
    #[command(after_help = EXIT_CODES)]
    List(SceneListArgs),
    /// Add a cylindrical obstacle standing on the table; prints its id.
    ///
    /// Exit 0 when the daemon added it, 2 when it rejected it (with the reason).
    /// --json prints one object: command, result, reason, reason_text, index
    /// (0 x, 1 y, 2 radius, 3 height), cycle, id (null if rejected).
    #[command(after_help = EXIT_CODES)]
    AddObstacle(AddObstacleArgs),
    /// Remove an obstacle by id.
    ///
    /// Exit 0 when removed, 2 when rejected (e.g. unknown_obstacle). --json
    /// prints one object: command, result, reason, reason_text, index, cycle,
    /// id.
    #[command(after_help = EXIT_CODES)]
    RemoveObstacle(RemoveObstacleArgs),
}

/// Flags of `scene list`.
#[derive(Debug, Args)]
pub struct SceneListArgs {
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Flags of `scene add-obstacle`.
#[derive(Debug, Args)]
pub struct AddObstacleArgs {
    /// Centre x on the table, metres (robot base frame).
    #[arg(long, value_name = "X", allow_hyphen_values = true)]
    pub x: f64,
    /// Centre y on the table, metres.
    #[arg(long, value_name = "Y", allow_hyphen_values = true)]
    pub y: f64,
    /// Radius, metres.
    #[arg(long, short = 'r', value_name = "R", allow_hyphen_values = true)]
    pub r: f64,
    /// Height above the table, metres.
    #[arg(
        long,
        value_name = "H",
        default_value_t = 0.3,
        allow_hyphen_values = true
    )]
    pub height: f64,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Flags of `scene remove-obstacle`.
#[derive(Debug, Args)]
pub struct RemoveObstacleArgs {
    /// The obstacle's id (see `mimic scene list`).
    #[arg(value_name = "ID")]
    pub id: u64,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Parses `X,Y`.
fn parse_xy(text: &str) -> Result<[f64; 2], String> {
    let v = parse_list(text)?;
    <[f64; 2]>::try_from(v.as_slice())
        .map_err(|_| format!("expected X,Y (two numbers), got {} in '{text}'", v.len()))
}

/// Parses `J1,...,J6`.
fn parse_joints(text: &str) -> Result<[f64; NUM_JOINTS], String> {
    let v = parse_list(text)?;
    <[f64; NUM_JOINTS]>::try_from(v.as_slice()).map_err(|_| {
        format!(
            "expected {NUM_JOINTS} joint angles in radians, got {} in '{text}'",
            v.len()
        )
    })
}

/// Parses a positive, finite number of seconds.
fn parse_seconds(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(s) if s.is_finite() && s > 0.0 => Ok(s),
        _ => Err(format!(
            "expected a positive number of seconds, got '{text}'"
        )),
    }
}

/// Parses comma-separated numbers. NaN and infinities parse, so that the
/// request builder reports them like the daemon would.
fn parse_list(text: &str) -> Result<Vec<f64>, String> {
    text.split(',')
        .map(|part| {
            let part = part.trim();
            part.parse::<f64>()
                .map_err(|_| format!("'{part}' is not a number"))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn the_command_line_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn lists_parse() {
        assert_eq!(parse_xy("0.6,-0.1").unwrap(), [0.6, -0.1]);
        assert_eq!(parse_xy(" 0.6 , 0.1 ").unwrap(), [0.6, 0.1]);
        assert!(parse_xy("0.6").is_err());
        assert!(parse_xy("0.6,x").is_err());
        assert!(parse_xy("nan,0").unwrap()[0].is_nan());
        assert_eq!(parse_joints("0,1,2,3,4,5").unwrap()[5], 5.0);
        assert!(parse_joints("0,1,2").is_err());
        assert_eq!(parse_seconds("2.5").unwrap(), 2.5);
        for bad in ["0", "-1", "nan", "inf", "x"] {
            assert!(parse_seconds(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn via_points_come_before_the_final_point() {
        let cli = Cli::try_parse_from([
            "mimic", "move", "--via", "0.6,0.1", "--via", "0.7,-0.1", "--xy", "0.65,0",
        ])
        .unwrap();
        let Command::Move(m) = cli.command else {
            panic!("not a move")
        };
        assert_eq!(m.via, vec![[0.6, 0.1], [0.7, -0.1]]);
        assert_eq!(m.xy, Some([0.65, 0.0]));
        assert!(Cli::try_parse_from(["mimic", "move"]).is_err());
        assert!(Cli::try_parse_from(["mimic", "move", "--via", "0.6,0.1"]).is_err());
        assert!(
            Cli::try_parse_from(["mimic", "move", "--xy", "0.6,0", "--joints", "0,0,0,0,0,0"])
                .is_err()
        );
    }

    #[test]
    fn new_subcommands_parse() {
        let cli = Cli::try_parse_from([
            "mimic",
            "record",
            "--out",
            "a.mcap",
            "--seconds",
            "2.5",
            "--images",
            "--json",
        ])
        .unwrap();
        let Command::Record(r) = cli.command else {
            panic!("not record")
        };
        assert_eq!((r.seconds, r.images, r.json), (Some(2.5), true, true));
        assert!(Cli::try_parse_from(["mimic", "record"]).is_err());
        assert!(Cli::try_parse_from(["mimic", "record", "--out", "a", "--seconds", "0"]).is_err());
        let cli = Cli::try_parse_from(["mimic", "replay", "a.mcap", "--verify"]).unwrap();
        assert!(matches!(
            cli.command,
            Command::Replay(ReplayArgs { verify: true, .. })
        ));
        let cli = Cli::try_parse_from(["mimic", "plot", "a.mcap", "--out", "a.svg"]).unwrap();
        let Command::Plot(p) = cli.command else {
            panic!("not plot")
        };
        assert_eq!((p.width, p.height), (1600, 1200));
        assert!(
            Cli::try_parse_from(["mimic", "plot", "a", "--out", "b.png", "--width", "5"]).is_err()
        );
        let cli = Cli::try_parse_from([
            "mimic",
            "scene",
            "add-obstacle",
            "--x",
            "0.6",
            "--y",
            "-0.1",
            "--r",
            "0.05",
        ])
        .unwrap();
        let Command::Scene(SceneArgs {
            command: SceneCommand::AddObstacle(a),
        }) = cli.command
        else {
            panic!("not add-obstacle")
        };
        assert_eq!((a.x, a.y, a.r, a.height), (0.6, -0.1, 0.05, 0.3));
        assert!(Cli::try_parse_from(["mimic", "scene", "remove-obstacle", "3"]).is_ok());
        assert!(Cli::try_parse_from(["mimic", "scene", "list", "--json"]).is_ok());
        assert!(Cli::try_parse_from(["mimic", "camera", "snapshot", "--out", "f.png"]).is_ok());
        assert!(Cli::try_parse_from(["mimic", "track", "--count", "3", "--json"]).is_ok());
    }

    #[test]
    fn prefix_is_global() {
        let cli = Cli::try_parse_from(["mimic", "status", "--prefix", "x"]).unwrap();
        assert_eq!(cli.prefix(), "x");
        let cli = Cli::try_parse_from(["mimic", "status"]).unwrap();
        assert_eq!(cli.prefix(), "mimic");
    }
}
