//! The scenario file: the constraints the robot learns, in order, and where
//! each one's human trajectory comes from.
//!
//! ```toml
//! # For every constraint: a human model trained in the image plane (pixels).
//! human_model = "human-image-model.json"
//! max_trials = 3000            # per constraint (optional)
//!
//! [[constraint]]
//! name = "small obstacle"      # optional
//! start = [0.65, -0.27]        # table plane, metres
//! end = [0.65, 0.27]
//! obstacle = { center = [0.66, 0.0], radius = 0.04 }   # optional
//!
//! [[constraint]]
//! start = [0.55, -0.2]
//! end = [0.72, 0.25]
//! human_csv = "reach.csv"      # instead of human_model: a tracked path
//! human_demo = 0               # its 0-based index in the file
//! human_units = "px"           # "px" or "m"; default from the header (u,v: px; x,y: m)
//! ```
//!
//! Optional sections: `[reward]` ([`RewardConfig`]), `[trajectory]`
//! (`coefficients`, `waypoints`, `duration_s`), `[qlearn]`
//! ([`QLearnConfig`]), `[tree_es]` ([`TreeEsConfig`]), `[engineered]` ([`EngineeredConfig`]) and, for offline
//! runs, `[scene]` and `[camera]` (the simulator's sections of the same names
//! in mimicd's TOML; online, the daemon's own are used). Relative paths are
//! relative to the scenario file. Unknown keys are errors.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use mimic_sim::{CameraConfig, SceneConfig, Workspace};

use super::engineered::EngineeredConfig;
use super::human_task::{CsvUnit, HumanSource, HumanTaskError};
use super::qlearn::QLearnConfig;
use super::reward::RewardConfig;
use super::robot::TableObstacle;
use super::tree_es::TreeEsConfig;

/// Default trial budget per constraint.
pub const DEFAULT_MAX_TRIALS: usize = 3000;

/// Why a scenario cannot be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    /// The file cannot be read.
    #[error("cannot read scenario {file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The cause.
        source: std::io::Error,
    },
    /// Not valid TOML, or a key is unknown or of the wrong type.
    #[error("scenario {file} is not valid: {message}")]
    Syntax {
        /// The file.
        file: String,
        /// The parser's message (with line and column).
        message: String,
    },
    /// A value is out of range or the file is inconsistent.
    #[error("scenario {file}: {problem}")]
    Invalid {
        /// The file.
        file: String,
        /// What is wrong, naming the constraint and field.
        problem: String,
    },
    /// A human trajectory source cannot be loaded.
    #[error("scenario {file}: {source}")]
    Human {
        /// The file.
        file: String,
        /// The cause.
        source: HumanTaskError,
    },
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    human_model: Option<String>,
    max_trials: Option<usize>,
    #[serde(default)]
    reward: RewardConfig,
    #[serde(default)]
    trajectory: TrajectoryFile,
    #[serde(default)]
    qlearn: QLearnConfig,
    #[serde(default)]
    tree_es: TreeEsConfig,
    #[serde(default)]
    engineered: EngineeredConfig,
    scene: Option<SceneConfig>,
    camera: Option<CameraConfig>,
    #[serde(default)]
    constraint: Vec<ConstraintFile>,
}

/// `[trajectory]`: the trajectory representation (all optional).
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryFile {
    /// DCT coefficients per axis, `m` (default 5).
    pub coefficients: Option<usize>,
    /// Way points, `N` (default 20).
    pub waypoints: Option<usize>,
    /// Seconds per movement (default 2.5).
    pub duration_s: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ConstraintFile {
    name: Option<String>,
    start: [f64; 2],
    end: [f64; 2],
    obstacle: Option<ObstacleFile>,
    human_csv: Option<String>,
    human_demo: Option<usize>,
    human_units: Option<CsvUnit>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObstacleFile {
    center: [f64; 2],
    radius: f64,
}

/// One constraint: start, end and obstacle in the robot's table plane, and
/// its human trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct Constraint {
    /// A name for reports (`constraint <k>` when the file gives none).
    pub name: String,
    /// Start, metres.
    pub start: [f64; 2],
    /// End, metres.
    pub end: [f64; 2],
    /// The obstacle, if any.
    pub obstacle: Option<TableObstacle>,
    /// Index into [`Scenario::sources`].
    pub source: usize,
    /// The demo of a CSV source (0-based).
    pub demo: Option<usize>,
}

/// Length of [`Constraint::vector`].
pub const CONSTRAINT_DIM: usize = 3;

/// The frame of a movement's start→end line in the table plane: the paper's
/// relative description of a constraint (§2.5, `p = B/A`). Coordinates in it
/// are along the line from the start and across it (positive to the left of
/// start→end, i.e. the line direction turned +90° about the vertical),
/// divided by the line's length `A`, so that what was learnt between one
/// pair of endpoints transfers to any other by rotation and scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineFrame {
    start: [f64; 2],
    along: [f64; 2],
    length: f64,
}

impl LineFrame {
    /// The frame of the line from `start` to `end` (`None` when they are
    /// less than a micrometre apart or not finite).
    pub fn new(start: [f64; 2], end: [f64; 2]) -> Option<Self> {
        let (dx, dy) = (end[0] - start[0], end[1] - start[1]);
        let length = dx.hypot(dy);
        (length.is_finite() && length > 1e-6 && start.iter().all(|v| v.is_finite())).then_some(
            Self {
                start,
                along: [dx / length, dy / length],
                length,
            },
        )
    }

    /// The line's length `A`, metres.
    pub fn length(&self) -> f64 {
        self.length
    }

    /// Table point `p` in the frame: (along, across) / `A`.
    pub fn to_frame(&self, p: [f64; 2]) -> [f64; 2] {
        let (dx, dy) = (p[0] - self.start[0], p[1] - self.start[1]);
        let [ux, uy] = self.along;
        [
            (dx * ux + dy * uy) / self.length,
            (-dx * uy + dy * ux) / self.length,
        ]
    }

    /// The table point of frame coordinates `q`.
    pub fn from_frame(&self, q: [f64; 2]) -> [f64; 2] {
        let [ux, uy] = self.along;
        let (a, c) = (q[0] * self.length, q[1] * self.length);
        [
            self.start[0] + a * ux - c * uy,
            self.start[1] + a * uy + c * ux,
        ]
    }
}

impl Constraint {
    /// The constraint vector the robot's memory is keyed by, relative to the
    /// movement as in the paper (`p = B/A`, §2.5): the obstacle centre along
    /// and across the start→end line and its radius, each divided by the
    /// line's length ([`LineFrame`]). Without an obstacle: the midpoint and
    /// radius 0, `[0.5, 0, 0]`. The start and end themselves are not in it:
    /// the memory stores its solutions in the line's frame and places them
    /// on each constraint's own start and end.
    pub fn vector(&self) -> Vec<f64> {
        let Some(frame) = LineFrame::new(self.start, self.end) else {
            return vec![0.5, 0.0, 0.0];
        };
        match self.obstacle {
            Some(o) => {
                let q = frame.to_frame(o.center);
                vec![q[0], q[1], o.radius / frame.length()]
            }
            None => vec![0.5, 0.0, 0.0],
        }
    }

    /// The frame of this constraint's start→end line (`None` only for a
    /// constraint whose start is its end, which a scenario refuses).
    pub fn frame(&self) -> Option<LineFrame> {
        LineFrame::new(self.start, self.end)
    }
}

/// A loaded scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The file it came from (for messages).
    pub file: String,
    /// The reward and success test.
    pub reward: RewardConfig,
    /// The trajectory representation's overrides.
    pub trajectory: TrajectoryFile,
    /// The paper learner's settings.
    pub qlearn: QLearnConfig,
    /// The `tree-es` learner's settings.
    pub tree_es: TreeEsConfig,
    /// The default learner's settings.
    pub engineered: EngineeredConfig,
    /// Trial budget per constraint.
    pub max_trials: usize,
    /// `[scene]` for offline runs.
    pub scene: Option<SceneConfig>,
    /// `[camera]` for offline runs.
    pub camera: Option<CameraConfig>,
    /// The constraints, in order.
    pub constraints: Vec<Constraint>,
    /// The human trajectory sources the constraints refer to.
    pub sources: Vec<HumanSource>,
}

impl Scenario {
    /// Reads and checks the scenario file `path` and loads its human sources.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            file: file.clone(),
            source,
        })?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::from_toml(&text, &file, &base)
    }

    /// Parses scenario `text` (named `file` in errors), relative paths
    /// resolved against `base`.
    pub fn from_toml(text: &str, file: &str, base: &Path) -> Result<Self, ScenarioError> {
        let invalid = |problem: String| ScenarioError::Invalid {
            file: file.to_owned(),
            problem,
        };
        let raw: ScenarioFile = toml::from_str(text).map_err(|e| ScenarioError::Syntax {
            file: file.to_owned(),
            message: e.to_string().trim_end().to_owned(),
        })?;
        if raw.constraint.is_empty() {
            return Err(invalid(
                "no [[constraint]] entries (each needs start = [x, y] and end = [x, y])".into(),
            ));
        }
        raw.reward.validate().map_err(invalid)?;
        raw.qlearn.validate().map_err(invalid)?;
        raw.tree_es.validate().map_err(invalid)?;
        let max_trials = raw.max_trials.unwrap_or(DEFAULT_MAX_TRIALS);
        if !(1..=1_000_000).contains(&max_trials) {
            return Err(invalid(format!(
                "max_trials = {max_trials} is not in 1..=1000000"
            )));
        }
        if let Some(scene) = &raw.scene {
            scene
                .validate()
                .map_err(|e| invalid(format!("[scene]: {e}")))?;
        }
        if let Some(camera) = &raw.camera {
            camera
                .validate()
                .map_err(|e| invalid(format!("[camera]: {e}")))?;
        }
        let resolve = |p: &str| -> PathBuf {
            let p = Path::new(p);
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                base.join(p)
            }
        };
        let human_err = |source| ScenarioError::Human {
            file: file.to_owned(),
            source,
        };
        let mut sources = Vec::new();
        let model_source = match &raw.human_model {
            Some(path) => {
                sources.push(HumanSource::from_model_file(&resolve(path)).map_err(human_err)?);
                Some(0)
            }
            None => None,
        };
        let mut constraints = Vec::with_capacity(raw.constraint.len());
        for (k, c) in raw.constraint.iter().enumerate() {
            let name = c.name.clone().unwrap_or_else(|| format!("constraint {k}"));
            let here = |what: String| invalid(format!("[[constraint]] {k} ({name}): {what}"));
            for (field, p) in [("start", c.start), ("end", c.end)] {
                if !p.iter().all(|v| v.is_finite()) {
                    return Err(here(format!("{field} = {p:?} is not finite")));
                }
            }
            if (c.start[0] - c.end[0]).hypot(c.start[1] - c.end[1]) < 0.01 {
                return Err(here("start and end are less than 1 cm apart".into()));
            }
            let obstacle = match &c.obstacle {
                None => None,
                Some(o) => {
                    if !(o.center.iter().all(|v| v.is_finite())
                        && o.radius.is_finite()
                        && o.radius > 0.0
                        && o.radius <= 0.5)
                    {
                        return Err(here(format!(
                            "obstacle center {:?} radius {} must be finite with radius in (0, 0.5] m",
                            o.center, o.radius
                        )));
                    }
                    for (field, p) in [("start", c.start), ("end", c.end)] {
                        if (p[0] - o.center[0]).hypot(p[1] - o.center[1]) <= o.radius {
                            return Err(here(format!("the {field} {p:?} is inside the obstacle")));
                        }
                    }
                    Some(TableObstacle {
                        center: o.center,
                        radius: o.radius,
                    })
                }
            };
            let (source, demo) = match (&c.human_csv, model_source) {
                (Some(csv), _) => {
                    let path = resolve(csv);
                    let unit = match c.human_units {
                        Some(u) => u,
                        None => guess_unit(&path),
                    };
                    let source = HumanSource::from_csv_file(&path, unit).map_err(human_err)?;
                    if let HumanSource::Csv { demos, .. } = &source {
                        check_csv_demo(demos, c.human_demo, csv).map_err(here)?;
                    }
                    sources.push(source);
                    (sources.len() - 1, c.human_demo)
                }
                (None, Some(s)) => {
                    if c.human_demo.is_some() || c.human_units.is_some() {
                        return Err(here("human_demo and human_units need human_csv".into()));
                    }
                    (s, None)
                }
                (None, None) => {
                    return Err(here(
                        "no human trajectory: give human_model = \"PATH\" at the top of the file \
                         or human_csv = \"PATH\" in this constraint"
                            .into(),
                    ));
                }
            };
            constraints.push(Constraint {
                name,
                start: c.start,
                end: c.end,
                obstacle,
                source,
                demo,
            });
        }
        Ok(Self {
            file: file.to_owned(),
            reward: raw.reward,
            trajectory: raw.trajectory,
            qlearn: raw.qlearn,
            tree_es: raw.tree_es,
            engineered: raw.engineered,
            max_trials,
            scene: raw.scene,
            camera: raw.camera,
            constraints,
            sources,
        })
    }

    /// Checks that every constraint's start and end lie in the robot's
    /// workspace (the quadrilateral its camera calibration covers).
    pub fn check_workspace(&self, workspace: &Workspace) -> Result<(), ScenarioError> {
        for (k, c) in self.constraints.iter().enumerate() {
            for (field, p) in [("start", c.start), ("end", c.end)] {
                if !workspace.contains(p[0], p[1]) {
                    return Err(ScenarioError::Invalid {
                        file: self.file.clone(),
                        problem: format!(
                            "[[constraint]] {k} ({}): {field} ({:.3}, {:.3}) m is outside the \
                             robot's workspace {:?}; the robot cannot reach or see it there",
                            c.name, p[0], p[1], workspace.corners
                        ),
                    });
                }
            }
        }
        Ok(())
    }
}

/// Checks, before any trial, that the CSV demo a constraint imitates exists
/// and has at least 3 distinct points (a shape to imitate, with a start and
/// an end that differ).
fn check_csv_demo(
    demos: &[mimic_human::demos::PointDemo],
    index: Option<usize>,
    file: &str,
) -> Result<(), String> {
    let k = match (index, demos.len()) {
        (Some(k), _) => k,
        (None, 1) => 0,
        (None, n) => {
            return Err(format!(
                "human_csv = \"{file}\" holds {n} demos; say which with human_demo = <0-based index>"
            ));
        }
    };
    let d = demos.get(k).ok_or_else(|| {
        format!(
            "human_demo = {k}, but human_csv = \"{file}\" holds {} demos",
            demos.len()
        )
    })?;
    let extent = d
        .points
        .iter()
        .flat_map(|p| [p.x.abs(), p.y.abs()])
        .fold(0.0_f64, f64::max)
        .max(1.0);
    let mut distinct: Vec<[f64; 2]> = Vec::new();
    for p in &d.points {
        let q = [p.x, p.y];
        if !distinct
            .iter()
            .any(|r| (r[0] - q[0]).hypot(r[1] - q[1]) <= 1e-9 * extent)
        {
            distinct.push(q);
        }
    }
    if distinct.len() < 3 {
        return Err(format!(
            "human_csv = \"{file}\" demo `{}` has {} distinct point(s); a human path needs at least 3",
            d.id,
            distinct.len()
        ));
    }
    let (first, last) = (d.points[0], d.points[d.points.len() - 1]);
    if (first.x - last.x).hypot(first.y - last.y) <= 1e-9 * extent {
        return Err(format!(
            "human_csv = \"{file}\" demo `{}` starts where it ends; it cannot be placed on the constraint's start and end",
            d.id
        ));
    }
    Ok(())
}

/// `px` if the CSV header names `u` and `v` columns, else `m`.
fn guess_unit(path: &Path) -> CsvUnit {
    let header = std::fs::read_to_string(path)
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| !l.trim().is_empty() && !l.trim_start().starts_with('#'))
                .map(str::to_owned)
        })
        .unwrap_or_default();
    let cols: Vec<&str> = header
        .split(',')
        .map(|c| c.trim().trim_matches('"'))
        .collect();
    if cols.contains(&"u") && cols.contains(&"v") {
        CsvUnit::Pixels
    } else {
        CsvUnit::Metres
    }
}

/// The obstacle series of the demo and the evaluation: `count` constraints
/// from [`NOMINAL_START`](mimic_human::synth::table::NOMINAL_START) to
/// [`NOMINAL_END`](mimic_human::synth::table::NOMINAL_END) around obstacles of
/// growing radius (0.025 to 0.065 m) whose centre moves along and across the
/// line, all inside the synthetic demonstrations' range, in an order in which
/// neighbours are close (as the paper's human network presents them).
pub fn obstacle_series(count: usize) -> Vec<Constraint> {
    use mimic_human::synth::table::{NOMINAL_END, NOMINAL_START};
    (0..count)
        .map(|k| {
            let s = if count > 1 {
                k as f64 / (count - 1) as f64
            } else {
                0.5
            };
            let along = 0.42 + 0.16 * s;
            let across = 0.01 * (std::f64::consts::PI * 3.0 * s).sin();
            let radius = 0.025 + 0.04 * s;
            let (a, b) = (NOMINAL_START, NOMINAL_END);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len = dx.hypot(dy);
            let center = [
                a[0] + along * dx - across * dy / len,
                a[1] + along * dy + across * dx / len,
            ];
            Constraint {
                name: format!(
                    "obstacle r={:.0} mm at ({:.3}, {:.3})",
                    radius * 1000.0,
                    center[0],
                    center[1]
                ),
                start: a,
                end: b,
                obstacle: Some(TableObstacle { center, radius }),
                source: 0,
                demo: None,
            }
        })
        .collect()
}

impl Scenario {
    /// A scenario of `constraints` whose human trajectories all come from
    /// `model` (source 0), with default settings otherwise.
    pub fn with_model(model: mimic_human::model::HumanModel, constraints: Vec<Constraint>) -> Self {
        Self::with_sources(vec![HumanSource::Model(Box::new(model))], constraints)
    }

    /// A scenario of `constraints` over the human `sources` they refer to
    /// ([`Constraint::source`]), with default settings otherwise.
    pub fn with_sources(sources: Vec<HumanSource>, constraints: Vec<Constraint>) -> Self {
        Self {
            file: "(built in)".into(),
            reward: RewardConfig::default(),
            trajectory: TrajectoryFile::default(),
            qlearn: QLearnConfig::default(),
            tree_es: TreeEsConfig::default(),
            engineered: EngineeredConfig::default(),
            max_trials: DEFAULT_MAX_TRIALS,
            scene: None,
            camera: None,
            constraints,
            sources,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).expect("write");
        p
    }

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("mimic-scenario-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("dir");
        d
    }

    const CSV: &str = "demo,t,u,v\n0,0.0,100,100\n0,0.5,150,120\n0,1.0,200,140\n";

    #[test]
    fn a_csv_scenario_loads_with_its_unit_from_the_header() {
        let d = tmp("csv");
        write(&d, "h.csv", CSV);
        let p = write(
            &d,
            "s.toml",
            "[[constraint]]\nstart = [0.5, -0.2]\nend = [0.7, 0.2]\nhuman_csv = \"h.csv\"\nhuman_demo = 0\n",
        );
        let s = Scenario::load(&p).expect("loads");
        assert_eq!(s.constraints.len(), 1);
        assert_eq!(s.constraints[0].name, "constraint 0");
        assert!(matches!(
            s.sources[0],
            HumanSource::Csv {
                unit: CsvUnit::Pixels,
                ..
            }
        ));
        assert_eq!(s.constraints[0].vector(), vec![0.5, 0.0, 0.0]);
    }

    #[test]
    fn bad_scenarios_name_what_is_wrong() {
        let d = tmp("bad");
        write(&d, "h.csv", CSV);
        write(
            &d,
            "two.csv",
            "demo,t,u,v\n0,0.0,100,100\n0,0.5,100,100\n0,1.0,200,140\n",
        );
        let cases = [
            ("", "no [[constraint]]"),
            (
                "[[constraint]]\nstart = [0.5, -0.2]\nend = [0.7, 0.2]\n",
                "no human trajectory",
            ),
            (
                "[[constraint]]\nstart = [0.5, -0.2]\nend = [0.7, 0.2]\nhuman_csv = \"missing.csv\"\n",
                "missing.csv",
            ),
            (
                "[[constraint]]\nstart = [0.5]\nend = [0.7, 0.2]\nhuman_csv = \"h.csv\"\n",
                "start",
            ),
            (
                "[[constraint]]\nstart = [0.5, -0.2]\nend = [0.7, 0.2]\nhuman_csv = \"h.csv\"\nspeed = 3\n",
                "speed",
            ),
            (
                "[[constraint]]\nstart = [0.5, -0.2]\nend = [0.7, 0.2]\nhuman_csv = \"h.csv\"\nobstacle = { center = [0.5, -0.2], radius = 0.05 }\n",
                "inside the obstacle",
            ),
            (
                "[[constraint]]\nstart = [0.5, -0.2]\nend = [0.7, 0.2]\nhuman_csv = \"h.csv\"\nobstacle = { center = [0.6, 0.0], radius = -1 }\n",
                "radius",
            ),
            (
                "[[constraint]]\nstart = [0.5, -0.2]\nend = [0.5, -0.2]\nhuman_csv = \"h.csv\"\n",
                "(constraint 0): start and end are less than 1 cm apart",
            ),
            (
                "[[constraint]]\nstart = [0.5, -0.2]\nend = [0.7, 0.2]\nhuman_csv = \"two.csv\"\n",
                "(constraint 0): human_csv = \"two.csv\" demo `0` has 2 distinct point(s)",
            ),
            (
                "[[constraint]]\nstart = [0.5, -0.2]\nend = [0.7, 0.2]\nhuman_csv = \"h.csv\"\nhuman_demo = 3\n",
                "human_demo = 3, but",
            ),
            (
                "max_trials = 0\n[[constraint]]\nstart = [0.5, -0.2]\nend = [0.7, 0.2]\nhuman_csv = \"h.csv\"\n",
                "max_trials",
            ),
            (
                "[reward]\nendpoint_tolerance_px = -1\n[[constraint]]\nstart = [0.5, -0.2]\nend = [0.7, 0.2]\nhuman_csv = \"h.csv\"\n",
                "endpoint_tolerance_px",
            ),
            (
                "human_model = \"nope.json\"\n[[constraint]]\nstart = [0.5, -0.2]\nend = [0.7, 0.2]\n",
                "nope.json",
            ),
        ];
        for (text, needle) in cases {
            let err = Scenario::from_toml(text, "s.toml", &d)
                .expect_err(text)
                .to_string();
            assert!(err.contains(needle), "{text:?}: {err}");
        }
    }

    #[test]
    fn constraints_outside_the_workspace_are_refused() {
        let d = tmp("ws");
        write(&d, "h.csv", CSV);
        let s = Scenario::from_toml(
            "[[constraint]]\nstart = [0.5, -0.2]\nend = [1.4, 0.2]\nhuman_csv = \"h.csv\"\n",
            "s.toml",
            &d,
        )
        .expect("parses");
        let err = s
            .check_workspace(&Workspace::default())
            .expect_err("outside")
            .to_string();
        assert!(err.contains("end (1.400, 0.200) m is outside"), "{err}");
    }
}
