//! The command line of `mimic-learner`: every subcommand and flag.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

/// Exit codes, shared by every subcommand.
pub const EXIT_CODES: &str = "\
Exit codes:
  0  success (generate: also when a request was outside the training range,
     which is answered with a warning on stderr)
  1  bad arguments (usage, malformed --start/--end/--constraint/--chain)
  2  unreadable or invalid input: demos, constraints or model file (the
     message names the file, line and column)
  3  the model could not be fitted, evaluated or used (too few demos,
     missing constraints, degenerate shapes, a model of the other kind)
  4  an output file could not be written
  5  transfer/feed: the robot failed (mimicd not running or gone, faulted,
     e-stopped, camera or calibration trouble); the robot model is not written
  6  transfer: a constraint was not solved within max_trials (the robot model
     is written with the solved ones); feed: the constraint was not met";

/// mimic-learner: learn how a person moves and generate new movements.
///
/// The human movement model of Al-Zubi & Sommer (2007) §2: demonstrations are
/// interpolated, sampled, aligned by rotation and scale and reduced by PCA; a
/// Dynamic Cell Structure network maps constraints (start/end, obstacle
/// position p = B/A, object size and orientation, any named columns) to PCA
/// coefficients; a generated shape is fitted to the requested start and end.
/// Set RUST_LOG=info for details.
#[derive(Debug, Parser)]
#[command(name = "mimic-learner", version, after_help = EXIT_CODES)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Fit a model to demonstrations and write it as JSON.
    #[command(after_help = EXIT_CODES)]
    Fit(FitArgs),
    /// Generate one trajectory from a model for a start, an end and constraints.
    ///
    /// Writes `t,x,y[,z]` (point models) or `demo,t,joint,x,y,z` (chain
    /// models). A constraint outside the training range is answered, with a
    /// warning on stderr.
    #[command(after_help = EXIT_CODES)]
    Generate(GenerateArgs),
    /// K-fold cross-validation of the model and both baselines.
    ///
    /// --json prints one object: mean_error, std_error, unit ("deg" for
    /// chains, the data's unit for points), neurons {mean, min, max},
    /// components, fold_components {mean, min, max}, explained (fraction per
    /// component), baselines {"mean_fit": {mean_error, std_error}, "nearest":
    /// {...}}, truth_error (synthetic data with a truth file: {mean_error,
    /// std_error, baselines, noise}), folds, repeats, tests, demos,
    /// constraints, synthetic (label or null), seed, gaps (what was done
    /// about tracker drop-outs: frames_filled, frames_cut, demos_split,
    /// pieces_dropped, and per demo).
    #[command(after_help = EXIT_CODES)]
    Cv(CvArgs),
    /// Write SYNTHETIC demonstrations of a movement class.
    ///
    /// Writes FILE (noisy demos), FILE.constraints.csv and FILE.truth.csv
    /// (noise-free) beside it (FILE's extension replaced), each labelled
    /// SYNTHETIC in its comment lines.
    #[command(after_help = EXIT_CODES)]
    Synth(SynthArgs),
    /// Evaluate a model on other demonstrations (e.g. another person's).
    ///
    /// Each demo is generated for its own start, end and constraints; the
    /// report has the fields of `cv` (folds = repeats = 1).
    #[command(after_help = EXIT_CODES)]
    Eval(EvalArgs),
    /// Split continuous recordings into single movements at speed minima.
    ///
    /// One demo per movement (ids `<clip>#<k>`), same format; prints what was
    /// cut and why (--json: as one JSON object). Tracker drop-outs are mended
    /// first (see --max-gap); a recording split at a long one gives pieces
    /// `<clip>~1`, `<clip>~2`, ... and movements `<clip>~1#1`, ...
    #[command(after_help = EXIT_CODES)]
    Segment(SegmentArgs),
    /// Plot the mean and ±1, 2, 3 standard deviations along the first modes
    /// (the paper's Fig. 6) as a PNG.
    #[command(after_help = EXIT_CODES)]
    Modes(ModesArgs),
    /// Teach the robot a scenario's constraints by trial and error through
    /// its camera (paper §3), continual learning, and write the robot model.
    ///
    /// Offline (--offline: the simulator in this process, fast camera) or
    /// online (--prefix P: a running mimicd, its camera frames). The first
    /// constraint starts from the null trajectory, every later one from the
    /// robot DCS's guess. Every executed trajectory is a trial, the four
    /// calibration moves included. --json prints {"constraints": [{"name",
    /// "trials", "reward", "hausdorff_px", "start_error_m", "end_error_m",
    /// "obstacle_clearance_m", "solved", ...}], "summary": {"first_trials",
    /// "later_trials_mean", "speedup", "solved_fraction", ...}}.
    #[command(after_help = EXIT_CODES)]
    Transfer(crate::transfer::TransferArgs),
    /// Propose the trajectory for a new constraint from the robot DCS, stream
    /// it to mimicd as a DCT goal, and report what the camera saw.
    #[command(after_help = EXIT_CODES)]
    Feed(crate::transfer::FeedArgs),
    /// Write a human model trained on SYNTHETIC obstacle-avoidance demos in
    /// the image plane (filmed by the simulator's default camera), for
    /// scenario files (human_model = "FILE.json").
    #[command(after_help = EXIT_CODES)]
    ImageModel(crate::transfer::ImageModelArgs),
    /// Compare the learners offline over many seeds on the built-in obstacle
    /// series: trials for the first and the later constraints, speed-up,
    /// solved fraction, trials per second.
    #[command(after_help = EXIT_CODES)]
    TransferEval(crate::transfer::TransferEvalArgs),
}

/// Points or chains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum KindArg {
    /// One point per frame (`demo,t,x,y[,z]`); for a chain file, the track of
    /// the last joint of --chain.
    Points,
    /// A chain of joints (`demo,t,joint,x,y,z`).
    Chain,
}

/// Whether the start and end positions are constraints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum EndpointsArg {
    /// When no --constraints file is given.
    Auto,
    /// Always.
    Always,
    /// Never.
    Never,
}

/// How `fit` decides what generates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SelectionArg {
    /// The paper as written: q by explained variance, the DCS of eq. 5
    /// (constant outputs, winner and neighbours), unbounded.
    Paper,
    /// The DCS settings grid chosen by inner folds on the PCA coefficients,
    /// unbounded (mimic before guarded selection).
    Search,
    /// Held-out scoring (leave-one-out up to 20 demos) of every DCS setting
    /// at several explained-variance levels and of the two baselines by the
    /// error of the generated movements; the DCS only if it beats the better
    /// baseline on the mean without a worse worst case; its output bounded and
    /// blended into the nearest training demo far from the training
    /// constraints.
    Guarded,
}

/// The movement classes of `synth`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ClassArg {
    /// Reaches of a right arm from one start to varying ends.
    Free,
    /// Reaches past an obstacle at p = B/A.
    Obstacle,
    /// 2D grasps, 9 hand markers, objects of varying size and orientation.
    Grasp,
    /// 2D handwriting-like strokes of one shape (--stroke), placed anywhere
    /// on the page, each deformed a little: the few-demonstration regime.
    Strokes,
}

/// The data options shared by `fit` and `cv`.
#[derive(Debug, Args)]
pub struct DataArgs {
    /// Demonstrations CSV (`demo,t,x,y[,z]` or `demo,t,joint,x,y,z`).
    #[arg(long, value_name = "FILE.csv")]
    pub demos: PathBuf,
    /// Points or chain [default: the file's kind].
    #[arg(long, value_enum)]
    pub kind: Option<KindArg>,
    /// The chain's joints, parent first, comma-separated; branches of a tree
    /// separated by `/` (e.g. `wrist,thumb1,thumb2/wrist,index1,index2`)
    /// [default: all joints in file order; the synthetic hand's tree].
    #[arg(long, value_name = "J1,J2,J3")]
    pub chain: Option<String>,
    /// Per-demo constraints CSV (`demo,<name>,...`).
    #[arg(long, value_name = "FILE.csv")]
    pub constraints: Option<PathBuf>,
    /// Whether the start and end positions are constraints too.
    #[arg(long, value_enum, default_value = "auto")]
    pub endpoints: EndpointsArg,
    /// Samples per movement at equal times (≥ 2).
    #[arg(long, value_name = "N", default_value_t = 50)]
    pub samples: usize,
    /// Fraction of variance the PCA components must explain, in (0, 1].
    #[arg(long, value_name = "F", default_value_t = 0.95)]
    pub explained: f64,
    /// Seed of every random choice (DCS training, CV shuffles).
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub seed: u64,
    /// Frame rate for demos whose times are NaN, frames/s.
    #[arg(long, value_name = "F")]
    pub fps: Option<f64>,
    /// Tracker drop-outs.
    #[command(flatten)]
    pub gaps: GapArgs,
    /// Unit of point positions in reports [default: from a synthetic file's
    /// label, else `units`].
    #[arg(long, value_name = "U")]
    pub unit: Option<String>,
    /// Folds of the training-only search of DCS settings (≥ 2; guarded
    /// selection uses leave-one-out up to 20 demos).
    #[arg(long, value_name = "K", default_value_t = 5)]
    pub inner_folds: usize,
    /// How the fit decides what generates (fit's report says what it chose
    /// and why).
    #[arg(long, value_enum, default_value = "guarded")]
    pub selection: SelectionArg,
    /// What differs between bodies, normalised before the model sees a chain.
    #[command(flatten)]
    pub body: BodyArgs,
}

/// Normalising chain demos into each person's body frame, so that a model of
/// one person generates for another (any of these turns it on; the model
/// keeps the settings and `eval` applies them to its test demos).
#[derive(Debug, Args)]
pub struct BodyArgs {
    /// Two joints whose direction is the body's x axis, e.g.
    /// `L_shoulder,R_shoulder` (x along them, z along --up; origin at the
    /// chain's base in the first frame).
    #[arg(long, value_name = "J1,J2")]
    pub body_frame: Option<String>,
    /// The recording's vertical, for --body-frame.
    #[arg(
        long,
        value_name = "X,Y,Z",
        default_value = "0,-1,0",
        allow_hyphen_values = true
    )]
    pub up: String,
    /// Divide positions by the chain's length (the sum of its links' mean
    /// lengths), so that constraints are fractions of the arm's reach.
    #[arg(long)]
    pub body_scale: bool,
    /// Mirror x in the body frame: a left limb seen as a right one.
    #[arg(long)]
    pub mirror: bool,
}

/// `fit`.
#[derive(Debug, Args)]
pub struct FitArgs {
    /// The data.
    #[command(flatten)]
    pub data: DataArgs,
    /// Where to write the model (JSON).
    #[arg(long, value_name = "MODEL.json")]
    pub out: PathBuf,
}

/// `generate`.
#[derive(Debug, Args)]
pub struct GenerateArgs {
    /// The model (from `fit`).
    #[arg(long, value_name = "MODEL.json")]
    pub model: PathBuf,
    /// Start: `X,Y[,Z]` (points); chains: one `X,Y,Z`, the end effector
    /// (last joint; the base stays at the training demos' mean), or the full
    /// pose, one `X,Y,Z` per joint in the model's order, separated by `;`.
    #[arg(long, value_name = "X,Y[,Z]", allow_hyphen_values = true)]
    pub start: String,
    /// End, as --start.
    #[arg(long, value_name = "X,Y[,Z]", allow_hyphen_values = true)]
    pub end: String,
    /// A named constraint (repeatable), e.g. `p=0.4`.
    #[arg(long = "constraint", value_name = "NAME=VALUE")]
    pub constraints: Vec<String>,
    /// Samples of the output [default: the model's].
    #[arg(long, value_name = "N")]
    pub samples: Option<usize>,
    /// Instead of what the model chose: `dcs` (its DCS, bounded if the
    /// model is guarded), `mean-fit` or `nearest`.
    #[arg(long, value_name = "M")]
    pub method: Option<String>,
    /// Where to write the trajectory (CSV).
    #[arg(long, value_name = "TRAJ.csv")]
    pub out: PathBuf,
    /// Print one JSON object on stdout: out, method, warnings, the
    /// constraints used, outside_training (whether any constraint is outside
    /// the training range), nearest_training {demo, distance} (distance in
    /// the constraint space scaled so that the training values span [0, 1]
    /// per constraint), blend (how far a guarded DCS gave way to the nearest
    /// demo's shape, 0..1).
    #[arg(long)]
    pub json: bool,
}

/// `cv`.
#[derive(Debug, Args)]
pub struct CvArgs {
    /// The data.
    #[command(flatten)]
    pub data: DataArgs,
    /// Folds (2..=number of demos).
    #[arg(long, value_name = "K")]
    pub folds: usize,
    /// Repeats, each a new shuffle.
    #[arg(long, value_name = "R", default_value_t = 1)]
    pub repeats: usize,
    /// Cross-validate on N demos drawn from the file (seeded by --seed)
    /// instead of all: the few-demonstration regime (with --folds N:
    /// leave-one-out).
    #[arg(long, value_name = "N")]
    pub subset: Option<usize>,
    /// Noise-free demos of synthetic data (same ids) for truth_error
    /// [default: FILE.truth.csv beside a synthetic --demos, if present].
    #[arg(long, value_name = "FILE.csv")]
    pub truth: Option<PathBuf>,
    /// Print the report as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// No progress lines on stderr.
    #[arg(long)]
    pub quiet: bool,
}

/// `synth`.
#[derive(Debug, Args)]
pub struct SynthArgs {
    /// The movement class.
    #[arg(long, value_enum)]
    pub class: ClassArg,
    /// Number of demos (1..=100000).
    #[arg(long, value_name = "N")]
    pub samples: usize,
    /// Seed.
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub seed: u64,
    /// Tracker noise σ: degrees for the arm and hand classes [default: 4.6,
    /// the paper's tracker]; strokes: per coordinate in units of the
    /// letter's size [default: 0.005].
    #[arg(long, value_name = "SIGMA")]
    pub noise: Option<f64>,
    /// The stroke of --class strokes: c, s, wave, loop, u, hook, spiral,
    /// zigzag.
    #[arg(long, value_name = "NAME")]
    pub stroke: Option<String>,
    /// Frame rate [default: 8 (arm), 8.5 (grasp), the paper's].
    #[arg(long, value_name = "F")]
    pub fps: Option<f64>,
    /// Where to write the demos (CSV); constraints and truth go beside it.
    #[arg(long, value_name = "FILE.csv")]
    pub out: PathBuf,
}

/// `eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// The model (from `fit`).
    #[arg(long, value_name = "MODEL.json")]
    pub model: PathBuf,
    /// Test demonstrations CSV.
    #[arg(long, value_name = "FILE.csv")]
    pub demos: PathBuf,
    /// Their constraints CSV (needed when the model has table constraints).
    #[arg(long, value_name = "FILE.csv")]
    pub constraints: Option<PathBuf>,
    /// Their noise-free truth [default: FILE.truth.csv beside synthetic demos].
    #[arg(long, value_name = "FILE.csv")]
    pub truth: Option<PathBuf>,
    /// Frame rate for demos whose times are NaN, frames/s.
    #[arg(long, value_name = "F")]
    pub fps: Option<f64>,
    /// Tracker drop-outs.
    #[command(flatten)]
    pub gaps: GapArgs,
    /// Mirror the test demos (in the model's body frame): a left limb tested
    /// against a model of right ones.
    #[arg(long)]
    pub mirror: bool,
    /// The vertical of the test recording, when its camera is not the
    /// training one's (a body-frame model; default: the model's --up).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub up: Option<String>,
    /// Print the report as one JSON object on stdout (with `gaps`: what was
    /// done about drop-outs; `within`: the model's held-out error on its own
    /// training demos and this error's ratio to it).
    #[arg(long)]
    pub json: bool,
}

/// What to do about tracker drop-outs, for every subcommand that reads
/// demonstrations.
#[derive(Debug, Args)]
pub struct GapArgs {
    /// A position that is exactly 0,0,0 (0,0 in 2-D) is a drop-out too, as a
    /// coordinate `nan` always is.
    #[arg(long)]
    pub zero_is_missing: bool,
    /// Drop-outs of up to N frames with valid frames on both sides are filled
    /// by linear interpolation; longer ones, and those at a demo's start or
    /// end, are cut out and split the demo into `<demo>~1`, `<demo>~2`, ...
    /// (pieces under 3 frames dropped); 0 fills nothing. A line on stderr
    /// says what was done.
    #[arg(long, value_name = "N", default_value_t = 3)]
    pub max_gap: usize,
}

/// `segment`.
#[derive(Debug, Args)]
pub struct SegmentArgs {
    /// Continuous recordings CSV.
    #[arg(long, value_name = "FILE.csv")]
    pub demos: PathBuf,
    /// Frame rate for recordings whose times are NaN, frames/s.
    #[arg(long, value_name = "F")]
    pub fps: Option<f64>,
    /// Tracker drop-outs (only those of --by and --joints count when
    /// --joints is given; of every joint otherwise).
    #[command(flatten)]
    pub gaps: GapArgs,
    /// Print one JSON object on stdout instead of the report: the report
    /// (options, by, clips [[id, frames]], records [{clip, frames, cut,
    /// times, peak_speed, bounds, verdict}]) and gaps (what was done about
    /// drop-outs); the report's summary line goes to stderr.
    #[arg(long)]
    pub json: bool,
    /// The joint whose speed cuts chain recordings (needed for chains).
    #[arg(long, value_name = "JOINT")]
    pub by: Option<String>,
    /// Keep only these joints in the output, comma-separated [default: all].
    #[arg(long, value_name = "J1,J2")]
    pub joints: Option<String>,
    /// Where to write the movements (CSV).
    #[arg(long, value_name = "FILE.csv")]
    pub out: PathBuf,
}

/// `modes`.
#[derive(Debug, Args)]
pub struct ModesArgs {
    /// The model (from `fit`).
    #[arg(long, value_name = "MODEL.json")]
    pub model: PathBuf,
    /// How many modes (1..=6, at most the model's components).
    #[arg(long, value_name = "N", default_value_t = 3)]
    pub modes: usize,
    /// Where to write the figure (PNG).
    #[arg(long, value_name = "FILE.png")]
    pub out: PathBuf,
}
