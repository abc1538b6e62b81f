//! The command line: every subcommand, flag and value parser of `mimic`.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};
use mimic_shm_types::NUM_JOINTS;

/// Exit codes, shared by every subcommand.
pub const EXIT_CODES: &str = "\
Exit codes:
  0  success (a command was accepted, a motion finished, a watch ended)
  1  error: no mimicd on the prefix, bad arguments, IPC failure, timeout
  2  the daemon (or the client-side check of the request) rejected the command
  3  the motion was aborted (stop, estop, fault, preemption, shutdown)";

/// mimic: the operator CLI of the mimic robot controller.
///
/// Talks to a running `mimicd` through iceoryx2 shared memory (`status`,
/// `watch`, `move`, `stop`, `estop`, `reset`) or starts one of its own
/// (`demo`).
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
    /// Print the daemon's current state (mode, joints, end effector, fault, limits).
    ///
    /// --json prints one object: mode ("idle", "moving", "stopping",
    /// "estopped", "faulted"), cycle, time_s, period_s, goal_id (null before
    /// the first goal), joints, joint_vel, setpoint, setpoint_vel (radians,
    /// rad/s), ee [x, y, z] (metres), fault (null or a name such as
    /// "following_error"), fault_joint (null or 0-based index),
    /// deadline_misses, compute_ns, limits {pos_min, pos_max, vel, acc, jerk},
    /// backend, prefix.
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
    /// setpoint (radians), ee [x, y, z] (metres) and fault. Gap lines do not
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
    /// Start a simulated daemon, draw a five-pointed star with the gripper, report.
    ///
    /// Starts its own `mimicd --backend sim --clock virtual` on a fresh prefix
    /// (demo-PID unless --prefix is given): the `mimicd` binary next to this
    /// executable if there is one (or --daemon-bin), otherwise the same control
    /// loop in-process. Then it moves the gripper to the star's first tip,
    /// traces the star through the state stream, prints what the arm did and
    /// shuts the daemon down.
    #[command(after_help = EXIT_CODES)]
    Demo(DemoArgs),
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
    fn prefix_is_global() {
        let cli = Cli::try_parse_from(["mimic", "status", "--prefix", "x"]).unwrap();
        assert_eq!(cli.prefix(), "x");
        let cli = Cli::try_parse_from(["mimic", "status"]).unwrap();
        assert_eq!(cli.prefix(), "mimic");
    }
}
