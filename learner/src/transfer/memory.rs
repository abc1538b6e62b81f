//! The robot's memory (§3.2.3, Fig. 14): an online DCS from constraints to
//! the coefficients that solved them, so that every later constraint starts
//! from its guess instead of the null trajectory; saved as the robot model.
//!
//! Constraints and solutions are kept relative to the movement (the paper's
//! `p = B/A`, §2.5): the key is [`Constraint::vector`] (the obstacle along and
//! across the start→end line and its radius, over the line's length), and the
//! stored coefficients are those of the solution's way points in the line's
//! frame ([`LineFrame`]). A guess is placed on the new constraint's own start
//! and end by the same rotation and scale, so what was learnt between one
//! pair of endpoints serves any other. The DCT is linear and the same on both
//! axes, so this placement of the `m` coefficients is exact.
//!
//! Each remembered solution also keeps what the robot saw doing it, its image
//! path and image Jacobian (a local linear map of how the coefficients move
//! the image path): the default learner starts a nearby constraint with one
//! Gauss-Newton step from the nearest remembered solution under its own map,
//! which is much better than recalling the nearest solution as it is. The
//! paper's learner uses the DCS's guess (constant outputs, eq. 5); the default
//! learner's DCS has local linear outputs.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::perception::FourCornerMap;
use mimic_human::dcs::{Dcs, DcsConfig, OutputMode};

use super::TrajectorySpec;
use super::reward::RewardConfig;
use super::scenario::{Constraint, LineFrame};
use super::search::Hint;

/// Version of the robot model file format (2: constraints relative to the
/// movement, solutions with their start and end).
pub const ROBOT_MODEL_FORMAT_VERSION: u32 = 2;

/// One solved constraint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Solution {
    /// The constraint's name in its scenario.
    pub name: String,
    /// The constraint vector, relative to the movement ([`Constraint::vector`]).
    pub constraint: Vec<f64>,
    /// The constraint's start, table plane, metres.
    pub start: [f64; 2],
    /// The constraint's end, metres.
    pub end: [f64; 2],
    /// The coefficients that solved it.
    pub theta: Vec<f64>,
    /// What the camera saw, `N` points, pixels.
    pub image: Vec<[f64; 2]>,
    /// The human path it imitated, `N` points, pixels.
    pub human: Vec<[f64; 2]>,
    /// The image Jacobian at the solution (row-major `2N x 2m`), when the
    /// learner kept one.
    pub jacobian: Option<Vec<f64>>,
}

/// Why a robot model cannot be used or written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ModelFileError {
    /// Reading or writing failed.
    #[error("robot model {file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The cause.
        source: std::io::Error,
    },
    /// Not a robot model, or of another format version.
    #[error("robot model {file} is not usable: {problem}")]
    Invalid {
        /// The file.
        file: String,
        /// What is wrong.
        problem: String,
    },
}

/// The robot model: what the robot learnt, for `mimic-learner feed` and for
/// continuing to learn.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotModel {
    /// [`ROBOT_MODEL_FORMAT_VERSION`].
    pub format_version: u32,
    /// The learner that trained it (`default`, `paper`, ...).
    pub mode: String,
    /// The trajectory representation.
    pub spec: TrajectorySpec,
    /// The four-corner map from the robot's calibration moves.
    pub map: FourCornerMap,
    /// The reward and success test it was trained with.
    pub reward: RewardConfig,
    /// Constraint → coefficients (`None` until the first solution).
    pub dcs: Option<Dcs>,
    /// The remembered solutions, in the order they were learnt.
    pub solutions: Vec<Solution>,
}

impl RobotModel {
    /// An empty model.
    pub fn new(mode: &str, spec: TrajectorySpec, map: FourCornerMap, reward: RewardConfig) -> Self {
        Self {
            format_version: ROBOT_MODEL_FORMAT_VERSION,
            mode: mode.to_owned(),
            spec,
            map,
            reward,
            dcs: None,
            solutions: Vec::new(),
        }
    }

    fn dcs_config(&self) -> DcsConfig {
        DcsConfig {
            max_units: 200,
            output: if self.mode == "default" {
                OutputMode::LocalLinear
            } else {
                OutputMode::Constant
            },
            ..DcsConfig::default()
        }
    }

    /// Remembers a solved constraint: a new unit of the DCS at its constraint
    /// ([`Dcs::insert`]) and the solution with its image path and Jacobian.
    pub fn remember(&mut self, solution: Solution) -> Result<(), String> {
        if solution.theta.len() != self.spec.dim() {
            return Err(format!(
                "a solution of {} coefficients does not fit this model's {}",
                solution.theta.len(),
                self.spec.dim()
            ));
        }
        let frame = LineFrame::new(solution.start, solution.end).ok_or_else(|| {
            format!(
                "solution {}: its start {:?} is its end {:?}",
                solution.name, solution.start, solution.end
            )
        })?;
        let relative = self.relative_of(&frame, &solution.theta);
        if self.dcs.is_none() {
            let net = Dcs::new_online(
                solution.constraint.len(),
                solution.theta.len(),
                self.dcs_config(),
            )
            .map_err(|e| format!("robot DCS: {e}"))?;
            self.dcs = Some(net);
        }
        if let Some(net) = self.dcs.as_mut() {
            net.insert(&solution.constraint, &relative)
                .map_err(|e| format!("robot DCS: {e}"))?;
        }
        self.solutions.push(solution);
        Ok(())
    }

    /// The spec of coefficients in a line's frame: the same basis, no origin.
    fn frame_spec(&self) -> TrajectorySpec {
        TrajectorySpec {
            origin: [0.0, 0.0],
            ..self.spec
        }
    }

    /// `theta` (absolute, about the spec's origin) as the coefficients of its
    /// way points in `frame`.
    fn relative_of(&self, frame: &LineFrame, theta: &[f64]) -> Vec<f64> {
        let points: Vec<[f64; 2]> = self
            .spec
            .decode(theta)
            .into_iter()
            .map(|p| frame.to_frame(p))
            .collect();
        self.frame_spec().encode(&points)
    }

    /// Coefficients in `frame` placed back in the table (about the spec's
    /// origin).
    fn absolute_of(&self, frame: &LineFrame, relative: &[f64]) -> Vec<f64> {
        let points: Vec<[f64; 2]> = self
            .frame_spec()
            .decode(relative)
            .into_iter()
            .map(|q| frame.from_frame(q))
            .collect();
        self.spec.encode(&points)
    }

    /// A remembered solution placed on `constraint`'s start and end.
    pub fn place(&self, solution: &Solution, constraint: &Constraint) -> Option<Vec<f64>> {
        let from = LineFrame::new(solution.start, solution.end)?;
        let to = constraint.frame()?;
        let theta = self.absolute_of(&to, &self.relative_of(&from, &solution.theta));
        theta.iter().all(|v| v.is_finite()).then_some(theta)
    }

    /// The DCS's guess of the coefficients for `constraint`, placed on its
    /// start and end (`None` before the first solution).
    pub fn guess(&self, constraint: &Constraint) -> Option<Vec<f64>> {
        let net = self.dcs.as_ref()?;
        let frame = constraint.frame()?;
        let relative = net
            .predict(&constraint.vector())
            .ok()
            .filter(|t| t.len() == self.spec.dim() && t.iter().all(|v| v.is_finite()))?;
        let theta = self.absolute_of(&frame, &relative);
        theta.iter().all(|v| v.is_finite()).then_some(theta)
    }

    /// How far apart two situations are: the relative constraints'
    /// Euclidean distance plus the endpoints' distance over the new line's
    /// length (so a solution at the same place with the same relative
    /// obstacle is nearest, and at other endpoints the relative obstacle
    /// counts most).
    fn distance(solution: &Solution, constraint: &Constraint) -> f64 {
        let c = constraint.vector();
        let rel: f64 = solution
            .constraint
            .iter()
            .zip(&c)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt();
        let length = constraint.frame().map_or(1.0, |f| f.length());
        let d = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
        rel + 0.5 * (d(solution.start, constraint.start) + d(solution.end, constraint.end)) / length
    }

    /// Up to `k` remembered solutions nearest `constraint`, nearest first,
    /// with their distances (see the relative constraint and endpoint
    /// distance documented on the private `distance`).
    pub fn neighbours(&self, constraint: &Constraint, k: usize) -> Vec<(&Solution, f64)> {
        let dim = constraint.vector().len();
        let mut all: Vec<(&Solution, f64)> = self
            .solutions
            .iter()
            .filter(|s| s.constraint.len() == dim)
            .map(|s| (s, Self::distance(s, constraint)))
            .collect();
        all.sort_by(|a, b| a.1.total_cmp(&b.1));
        all.truncate(k);
        all
    }

    /// The remembered solution nearest `constraint`.
    pub fn nearest(&self, constraint: &Constraint) -> Option<&Solution> {
        self.neighbours(constraint, 1).first().map(|(s, _)| *s)
    }

    /// A solution's local linear model of the image path, if it kept a
    /// Jacobian. It holds where the solution was learnt: its image path and
    /// Jacobian are those of its own endpoints.
    pub fn hint_of(solution: &Solution) -> Option<Hint> {
        Some(Hint {
            theta: solution.theta.clone(),
            image: solution.image.clone(),
            jacobian: solution.jacobian.clone()?,
        })
    }

    /// Takes `map` as the robot's calibration after the camera moved. The
    /// remembered coefficients stay valid (they are table coordinates), but
    /// what each solution saw (its image path and Jacobian) was seen by the
    /// old camera: it is dropped, so no hint comes from it.
    pub fn recalibrated(&mut self, map: FourCornerMap) {
        self.map = map;
        for s in &mut self.solutions {
            // Emptied, not set to NaN: JSON has no NaN, and a saved model
            // must load again.
            s.jacobian = None;
            s.image.clear();
        }
    }

    /// Units in the DCS.
    pub fn units(&self) -> usize {
        self.dcs.as_ref().map_or(0, Dcs::len)
    }

    /// Reads a model and checks its version and sizes.
    pub fn load(path: &Path) -> Result<Self, ModelFileError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ModelFileError::Io {
            file: file.clone(),
            source,
        })?;
        let invalid = |problem: String| ModelFileError::Invalid {
            file: file.clone(),
            problem,
        };
        let model: RobotModel = serde_json::from_str(&text).map_err(|e| invalid(format!("{e}")))?;
        if model.format_version != ROBOT_MODEL_FORMAT_VERSION {
            return Err(invalid(format!(
                "format version {} (this build reads {ROBOT_MODEL_FORMAT_VERSION})",
                model.format_version
            )));
        }
        model.spec.validate().map_err(|e| invalid(e.to_string()))?;
        if let Some(net) = &model.dcs {
            net.validate()
                .map_err(|e| invalid(format!("robot DCS: {e}")))?;
        }
        for (k, s) in model.solutions.iter().enumerate() {
            if s.theta.len() != model.spec.dim() {
                return Err(invalid(format!(
                    "solution {k} has {} coefficients",
                    s.theta.len()
                )));
            }
        }
        Ok(model)
    }

    /// Writes the model to `path` atomically (a temporary file beside it,
    /// then a rename): an existing file is replaced whole or not at all.
    pub fn save(&self, path: &Path) -> Result<(), ModelFileError> {
        let file = path.display().to_string();
        let io = |source| ModelFileError::Io {
            file: file.clone(),
            source,
        };
        let text = serde_json::to_string_pretty(self).map_err(|e| ModelFileError::Invalid {
            file: file.clone(),
            problem: e.to_string(),
        })?;
        crate::files::write_atomic(path, (text + "\n").as_bytes()).map_err(io)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(mode: &str) -> RobotModel {
        let map = FourCornerMap::new(
            [[0.45, -0.35], [0.80, -0.35], [0.80, 0.35], [0.45, 0.35]],
            [
                [300.0, 400.0],
                [320.0, 300.0],
                [500.0, 300.0],
                [520.0, 400.0],
            ],
        )
        .expect("map");
        RobotModel::new(
            mode,
            TrajectorySpec::new([0.625, 0.0]),
            map,
            RewardConfig::default(),
        )
    }

    fn constraint(c: f64) -> Constraint {
        Constraint {
            name: format!("c{c}"),
            start: [0.6, -0.2],
            end: [0.6, 0.2],
            obstacle: Some(super::super::TableObstacle {
                center: [c, 0.0],
                radius: 0.05,
            }),
            source: 0,
            demo: None,
        }
    }

    fn solution(c: f64) -> Solution {
        let k = constraint(c);
        Solution {
            name: k.name.clone(),
            constraint: k.vector(),
            start: k.start,
            end: k.end,
            theta: (0..10).map(|i| (c - 0.6) * i as f64).collect(),
            image: vec![[0.0; 2]; 20],
            human: vec![[0.0; 2]; 20],
            jacobian: Some(vec![0.5; 400]),
        }
    }

    #[test]
    fn remembered_solutions_are_recalled_and_guessed() {
        for mode in ["default", "paper"] {
            let mut m = model(mode);
            assert!(m.guess(&constraint(0.6)).is_none());
            m.remember(solution(0.6)).expect("remember");
            m.remember(solution(0.7)).expect("remember");
            m.remember(solution(0.65)).expect("remember");
            let g = m.guess(&constraint(0.7)).expect("guess");
            for (a, b) in g.iter().zip(&solution(0.7).theta) {
                assert!((a - b).abs() < 1e-3, "{mode}: {a} vs {b}");
            }
            assert_eq!(m.nearest(&constraint(0.69)).expect("nearest").name, "c0.7");
            assert!(RobotModel::hint_of(m.nearest(&constraint(0.69)).expect("nearest")).is_some());
        }
    }

    /// The same relative situation between other endpoints (rotated by 90°
    /// and half as long) gets the remembered path rotated and scaled onto
    /// them: what was learnt at one pair of endpoints transfers.
    #[test]
    fn a_solution_is_placed_on_other_endpoints_by_rotation_and_scale() {
        let mut m = model("paper");
        let sol = solution(0.65);
        m.remember(sol.clone()).expect("remember");
        let frame = constraint(0.65).frame().expect("frame");
        let moved = Constraint {
            name: "moved".into(),
            start: [0.55, 0.0],
            end: [0.75, 0.0],
            obstacle: Some(super::super::TableObstacle {
                center: [0.65, -0.025],
                radius: 0.025,
            }),
            source: 0,
            demo: None,
        };
        for (a, b) in moved.vector().iter().zip(&sol.constraint) {
            assert!(
                (a - b).abs() < 1e-12,
                "{:?} vs {:?}",
                moved.vector(),
                sol.constraint
            );
        }
        let to = moved.frame().expect("frame");
        let want: Vec<[f64; 2]> = m
            .spec
            .decode(&sol.theta)
            .into_iter()
            .map(|p| to.from_frame(frame.to_frame(p)))
            .collect();
        for theta in [
            m.place(&sol, &moved).expect("placed"),
            m.guess(&moved).expect("guess"),
        ] {
            for (p, q) in m.spec.decode(&theta).iter().zip(&want) {
                assert!((p[0] - q[0]).hypot(p[1] - q[1]) < 1e-9, "{p:?} vs {q:?}");
            }
        }
    }

    /// Regression: a model recalibrated after a camera nudge must save and
    /// load again (NaN image points would be written as JSON nulls).
    #[test]
    fn a_recalibrated_model_saves_and_loads_without_its_old_views() {
        let dir = std::env::temp_dir().join(format!("mimic-robot-recal-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("robot.json");
        let mut m = model("default");
        m.remember(solution(0.6)).expect("remember");
        let map = m.map;
        m.recalibrated(map);
        m.save(&path).expect("save");
        let back = RobotModel::load(&path).expect("load");
        assert!(back.solutions[0].jacobian.is_none() && back.solutions[0].image.is_empty());
        assert!(RobotModel::hint_of(&back.solutions[0]).is_none());
        assert_eq!(back.guess(&constraint(0.6)), m.guess(&constraint(0.6)));
    }

    #[test]
    fn save_and_load_round_trip_and_bad_files_are_refused() {
        let dir = std::env::temp_dir().join(format!("mimic-robot-model-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("robot.json");
        let mut m = model("default");
        m.remember(solution(0.6)).expect("remember");
        m.save(&path).expect("save");
        let back = RobotModel::load(&path).expect("load");
        assert_eq!(back.solutions, m.solutions);
        assert_eq!(back.guess(&constraint(0.6)), m.guess(&constraint(0.6)));
        std::fs::write(&path, "{}").expect("write");
        assert!(RobotModel::load(&path).is_err());
        let text = serde_json::to_string(&m)
            .expect("json")
            .replace("\"format_version\":2", "\"format_version\":9");
        std::fs::write(&path, text).expect("write");
        let err = RobotModel::load(&path).expect_err("version").to_string();
        assert!(err.contains("format version 9"), "{err}");
    }
}
