//! The robot's memory (§3.2.3, Fig. 14): an online DCS from constraints to
//! the coefficients that solved them, so that every later constraint starts
//! from its guess instead of the null trajectory; saved as the robot model.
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

use crate::dcs::{Dcs, DcsConfig, OutputMode};
use crate::perception::FourCornerMap;

use super::TrajectorySpec;
use super::reward::RewardConfig;
use super::search::Hint;

/// Version of the robot model file format.
pub const ROBOT_MODEL_FORMAT_VERSION: u32 = 1;

/// One solved constraint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Solution {
    /// The constraint's name in its scenario.
    pub name: String,
    /// The constraint vector ([`Constraint::vector`](super::scenario::Constraint::vector)).
    pub constraint: Vec<f64>,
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
            net.insert(&solution.constraint, &solution.theta)
                .map_err(|e| format!("robot DCS: {e}"))?;
        }
        self.solutions.push(solution);
        Ok(())
    }

    /// The DCS's guess of the coefficients for `constraint` (`None` before
    /// the first solution).
    pub fn guess(&self, constraint: &[f64]) -> Option<Vec<f64>> {
        let net = self.dcs.as_ref()?;
        net.predict(constraint)
            .ok()
            .filter(|t| t.len() == self.spec.dim() && t.iter().all(|v| v.is_finite()))
    }

    /// The remembered solution nearest `constraint` (Euclidean, metres).
    pub fn nearest(&self, constraint: &[f64]) -> Option<&Solution> {
        let d2 = |s: &Solution| -> f64 {
            s.constraint
                .iter()
                .zip(constraint)
                .map(|(a, b)| (a - b) * (a - b))
                .sum()
        };
        self.solutions
            .iter()
            .filter(|s| s.constraint.len() == constraint.len())
            .min_by(|a, b| d2(a).total_cmp(&d2(b)))
    }

    /// The nearest solution's local linear model, if it kept a Jacobian.
    pub fn hint(&self, constraint: &[f64]) -> Option<Hint> {
        let s = self.nearest(constraint)?;
        Some(Hint {
            theta: s.theta.clone(),
            image: s.image.clone(),
            jacobian: s.jacobian.clone()?,
        })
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
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "robot-model.json".into());
        let tmp = path.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
        std::fs::write(&tmp, text + "\n").map_err(io)?;
        std::fs::rename(&tmp, path).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            io(e)
        })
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

    fn solution(c: f64) -> Solution {
        Solution {
            name: format!("c{c}"),
            constraint: vec![0.6, -0.2, 0.6, 0.2, c, 0.0, 0.05],
            theta: (0..10).map(|k| c * k as f64).collect(),
            image: vec![[0.0; 2]; 20],
            human: vec![[0.0; 2]; 20],
            jacobian: Some(vec![0.5; 400]),
        }
    }

    #[test]
    fn remembered_solutions_are_recalled_and_guessed() {
        for mode in ["default", "paper"] {
            let mut m = model(mode);
            assert!(m.guess(&solution(0.6).constraint).is_none());
            m.remember(solution(0.6)).expect("remember");
            m.remember(solution(0.7)).expect("remember");
            m.remember(solution(0.65)).expect("remember");
            let g = m.guess(&solution(0.7).constraint).expect("guess");
            for (a, b) in g.iter().zip(&solution(0.7).theta) {
                assert!((a - b).abs() < 1e-3, "{mode}: {a} vs {b}");
            }
            assert_eq!(
                m.nearest(&solution(0.69).constraint).expect("nearest").name,
                "c0.7"
            );
            assert!(m.hint(&solution(0.69).constraint).is_some());
        }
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
        assert_eq!(
            back.guess(&solution(0.6).constraint),
            m.guess(&solution(0.6).constraint)
        );
        std::fs::write(&path, "{}").expect("write");
        assert!(RobotModel::load(&path).is_err());
        let text = serde_json::to_string(&m)
            .expect("json")
            .replace("\"format_version\":1", "\"format_version\":9");
        std::fs::write(&path, text).expect("write");
        let err = RobotModel::load(&path).expect_err("version").to_string();
        assert!(err.contains("format version 9"), "{err}");
    }
}
