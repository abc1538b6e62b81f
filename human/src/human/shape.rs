//! The five steps of §2.3.1 in one: a shape model fitted to a set of demos.

use super::HumanError;
use super::align::{
    AlignOptions, RotationFreedom, Similarity, align_directions, align_points, fit_directions,
    fit_directions_to_endpoints, fit_points, fit_points_to_endpoints,
};
use super::angles::AngleFrame;
use super::bspline::{resample_frames, resample_points};
use super::directions::{DirectionPath, Links};
use super::pca::{Components, Pca};
use crate::demos::{ChainDemo, PointDemo};
use nalgebra::Vector3;

/// What a shape model describes.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ShapeKind {
    /// Kinematic chains (or trees): direction vectors of these links.
    Chain {
        /// The links, over the demos' joints in order.
        links: Links,
    },
    /// Point trajectories of this dimension (2 or 3).
    Points {
        /// 2 or 3.
        dim: usize,
    },
}

/// A sampled movement: direction vectors (chains) or points.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "ShapeRepr", into = "ShapeRepr")]
pub enum Shape {
    /// A chain's links as direction vectors.
    Directions(DirectionPath),
    /// A point's positions (`z = 0` in 2D).
    Points(Vec<Vector3<f64>>),
}

#[derive(serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
enum ShapeRepr {
    Directions(DirectionPath),
    Points(Vec<[f64; 3]>),
}

impl From<Shape> for ShapeRepr {
    fn from(s: Shape) -> Self {
        match s {
            Shape::Directions(d) => Self::Directions(d),
            Shape::Points(p) => Self::Points(p.iter().map(|p| [p.x, p.y, p.z]).collect()),
        }
    }
}

impl TryFrom<ShapeRepr> for Shape {
    type Error = HumanError;

    fn try_from(r: ShapeRepr) -> Result<Self, HumanError> {
        Ok(match r {
            ShapeRepr::Directions(d) => Self::Directions(d),
            ShapeRepr::Points(p) => {
                if let Some((k, v)) = p.iter().flatten().enumerate().find(|(_, v)| !v.is_finite()) {
                    return Err(HumanError::NotFinite {
                        what: "point coordinate",
                        index: k,
                        value: *v,
                    });
                }
                Self::Points(p.iter().map(|p| Vector3::new(p[0], p[1], p[2])).collect())
            }
        })
    }
}

/// Settings of [`ShapeModel`] fitting.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ShapeOptions {
    /// Samples per movement at equal times, ≥ 2. Default 50.
    pub samples: usize,
    /// Alignment settings (2D point demos always rotate about z only).
    pub align: AlignOptions,
    /// How many principal components to keep. Default 95 % of the variance.
    pub components: Components,
}

impl Default for ShapeOptions {
    fn default() -> Self {
        Self {
            samples: 50,
            align: AlignOptions::default(),
            components: Components::default(),
        }
    }
}

/// What fitting learnt about one training demo.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainingShape {
    /// The demo's id.
    pub id: String,
    /// The transform that brought it onto the mean.
    pub transform: Similarity,
    /// Its PCA coefficients `b` (eq. 4), one per kept component.
    pub coefficients: Vec<f64>,
}

/// The intrinsic-feature model of §2.3.1: the aligned mean, the PCA of the
/// aligned demos, and what is needed to go from coefficients back to a movement.
///
/// Chains: features are the [`AngleFrame`] angles of the aligned direction paths
/// about the mean. Points: features are the aligned positions relative to the
/// start (`dim` per sample).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapeModel {
    /// Chains or points.
    pub kind: ShapeKind,
    /// Samples per movement.
    pub samples: usize,
    /// Alignment settings used (and used again to place shapes).
    pub align: AlignOptions,
    /// The aligned mean: directions (chains) or points from the origin.
    pub mean: Shape,
    /// Chains: each link's mean length over the training demos; points: empty.
    pub lengths: Vec<f64>,
    /// PCA of the features.
    pub pca: Pca,
}

/// A chain demo interpolated, sampled at `samples` equal times and turned into
/// direction vectors of `links` (steps 1-3).
pub fn chain_directions(
    demo: &ChainDemo,
    links: &Links,
    samples: usize,
) -> Result<DirectionPath, HumanError> {
    let frames =
        resample_frames(&demo.t, &demo.frames, samples).map_err(|e| e.in_demo(&demo.id))?;
    if demo.joints.len() != links.joints() {
        return Err(HumanError::Mismatch {
            what: "joints of the demo",
            expected: links.joints(),
            got: demo.joints.len(),
        }
        .in_demo(&demo.id));
    }
    DirectionPath::from_frames(&frames, links).map_err(|e| e.in_demo(&demo.id))
}

/// A point demo interpolated and sampled at `samples` equal times (steps 1-2).
pub fn point_path(demo: &PointDemo, samples: usize) -> Result<Vec<Vector3<f64>>, HumanError> {
    resample_points(&demo.t, &demo.points, samples).map_err(|e| e.in_demo(&demo.id))
}

impl ShapeModel {
    /// Fits the model to chain demos (at least 2, joints in the order `links`
    /// refers to).
    pub fn fit_chains(
        demos: &[ChainDemo],
        links: &Links,
        opts: &ShapeOptions,
    ) -> Result<(Self, Vec<TrainingShape>), HumanError> {
        let paths = demos
            .iter()
            .map(|d| chain_directions(d, links, opts.samples))
            .collect::<Result<Vec<_>, _>>()?;
        let alignment = align_directions(&paths, &opts.align)?;
        let frame = AngleFrame::new(alignment.mean.clone());
        let features = alignment
            .aligned
            .iter()
            .map(|p| frame.to_angles(p))
            .collect::<Result<Vec<_>, _>>()?;
        let pca = Pca::fit(&features, opts.components)?;
        let mut lengths = vec![0.0; links.len()];
        for d in demos {
            for (l, v) in lengths.iter_mut().zip(links.lengths(&d.frames)?) {
                *l += v / demos.len() as f64;
            }
        }
        let training = demos
            .iter()
            .zip(&alignment.transforms)
            .zip(&features)
            .map(|((d, t), f)| {
                Ok(TrainingShape {
                    id: d.id.clone(),
                    transform: *t,
                    coefficients: pca.project(f)?,
                })
            })
            .collect::<Result<Vec<_>, HumanError>>()?;
        let model = Self {
            kind: ShapeKind::Chain {
                links: links.clone(),
            },
            samples: opts.samples,
            align: opts.align,
            mean: Shape::Directions(alignment.mean),
            lengths,
            pca,
        };
        Ok((model, training))
    }

    /// Fits the model to point demos (at least 2, all of one dimension).
    pub fn fit_points(
        demos: &[PointDemo],
        opts: &ShapeOptions,
    ) -> Result<(Self, Vec<TrainingShape>), HumanError> {
        let dim = demos.first().map_or(3, |d| d.dim);
        if let Some(d) = demos.iter().find(|d| d.dim != dim) {
            return Err(HumanError::Mismatch {
                what: "dimension of the point demos",
                expected: dim,
                got: d.dim,
            }
            .in_demo(&d.id));
        }
        let mut align = opts.align;
        if dim == 2 {
            align.rotation = RotationFreedom::AboutZ;
        }
        let paths = demos
            .iter()
            .map(|d| point_path(d, opts.samples))
            .collect::<Result<Vec<_>, _>>()?;
        let alignment = align_points(&paths, &align)?;
        let features: Vec<Vec<f64>> = alignment.aligned.iter().map(|p| flatten(p, dim)).collect();
        let pca = Pca::fit(&features, opts.components)?;
        let training = demos
            .iter()
            .zip(&alignment.transforms)
            .zip(&features)
            .map(|((d, t), f)| {
                Ok(TrainingShape {
                    id: d.id.clone(),
                    transform: *t,
                    coefficients: pca.project(f)?,
                })
            })
            .collect::<Result<Vec<_>, HumanError>>()?;
        let model = Self {
            kind: ShapeKind::Points { dim },
            samples: opts.samples,
            align,
            mean: Shape::Points(alignment.mean),
            lengths: Vec::new(),
            pca,
        };
        Ok((model, training))
    }

    /// Checks a (deserialised) model: the PCA, and that its dimension matches the
    /// kind, samples and mean.
    pub fn validate(&self) -> Result<(), HumanError> {
        self.pca.validate()?;
        let bad = |problem: String| Err(HumanError::BadModel { problem });
        let want = match (&self.kind, &self.mean) {
            (ShapeKind::Chain { links }, Shape::Directions(m)) => {
                if m.samples() != self.samples || m.links() != links.len() {
                    return bad(format!(
                        "mean path has {} samples of {} links, the model {} of {}",
                        m.samples(),
                        m.links(),
                        self.samples,
                        links.len()
                    ));
                }
                if self.lengths.len() != links.len()
                    || !self.lengths.iter().all(|l| l.is_finite() && *l > 0.0)
                {
                    return bad(format!(
                        "{} link lengths for {} links",
                        self.lengths.len(),
                        links.len()
                    ));
                }
                2 * self.samples * links.len()
            }
            (ShapeKind::Points { dim }, Shape::Points(m)) => {
                if *dim != 2 && *dim != 3 {
                    return bad(format!("point dimension {dim} is not 2 or 3"));
                }
                if m.len() != self.samples {
                    return bad(format!(
                        "mean has {} samples, the model {}",
                        m.len(),
                        self.samples
                    ));
                }
                dim * self.samples
            }
            _ => return bad("the mean's kind is not the model's".into()),
        };
        if self.pca.dim() != want {
            return bad(format!("PCA dimension {} is not {want}", self.pca.dim()));
        }
        Ok(())
    }

    /// A chain demo as this model samples it (steps 1-3; its joints in the order
    /// of the model's links).
    pub fn prepare_chain(&self, demo: &ChainDemo) -> Result<DirectionPath, HumanError> {
        match &self.kind {
            ShapeKind::Chain { links } => chain_directions(demo, links, self.samples),
            ShapeKind::Points { .. } => Err(self.wrong_kind()),
        }
    }

    /// A point demo as this model samples it (steps 1-2).
    pub fn prepare_points(&self, demo: &PointDemo) -> Result<Vec<Vector3<f64>>, HumanError> {
        match &self.kind {
            ShapeKind::Points { .. } => point_path(demo, self.samples),
            ShapeKind::Chain { .. } => Err(self.wrong_kind()),
        }
    }

    fn wrong_kind(&self) -> HumanError {
        HumanError::BadModel {
            problem: format!("the model is of {:?}, not of this kind of demo", self.kind),
        }
    }

    /// The features of an aligned shape (angles about the mean, or positions
    /// relative to the start).
    pub fn features(&self, aligned: &Shape) -> Result<Vec<f64>, HumanError> {
        match (&self.kind, &self.mean, aligned) {
            (ShapeKind::Chain { .. }, Shape::Directions(mean), Shape::Directions(p)) => {
                AngleFrame::new(mean.clone()).to_angles(p)
            }
            (ShapeKind::Points { dim }, Shape::Points(_), Shape::Points(p)) => {
                if p.len() != self.samples {
                    return Err(HumanError::Mismatch {
                        what: "samples of the shape",
                        expected: self.samples,
                        got: p.len(),
                    });
                }
                let p0 = p[0];
                Ok(flatten(&p.iter().map(|q| q - p0).collect::<Vec<_>>(), *dim))
            }
            _ => Err(self.wrong_kind()),
        }
    }

    /// The canonical (aligned) shape of feature vector `features`.
    pub fn shape_from_features(&self, features: &[f64]) -> Result<Shape, HumanError> {
        match (&self.kind, &self.mean) {
            (ShapeKind::Chain { .. }, Shape::Directions(mean)) => AngleFrame::new(mean.clone())
                .from_angles(features)
                .map(Shape::Directions),
            (ShapeKind::Points { dim }, Shape::Points(_)) => {
                if features.len() != dim * self.samples {
                    return Err(HumanError::Mismatch {
                        what: "point features",
                        expected: dim * self.samples,
                        got: features.len(),
                    });
                }
                Ok(Shape::Points(
                    features
                        .chunks(*dim)
                        .map(|c| Vector3::new(c[0], c[1], if *dim == 3 { c[2] } else { 0.0 }))
                        .collect(),
                ))
            }
            _ => Err(self.wrong_kind()),
        }
    }

    /// Eq. 3 and back: the canonical shape of PCA coefficients `b`.
    pub fn shape(&self, b: &[f64]) -> Result<Shape, HumanError> {
        self.shape_from_features(&self.pca.reconstruct(b)?)
    }

    /// A sampled shape in its own frame (from [`ShapeModel::prepare_chain`] or
    /// [`ShapeModel::prepare_points`]) brought onto the mean, and its
    /// coefficients (eq. 4): what the model makes of an unseen demo.
    pub fn encode(&self, shape: &Shape) -> Result<(Similarity, Vec<f64>), HumanError> {
        let (t, aligned) = match (&self.mean, shape) {
            (Shape::Directions(mean), Shape::Directions(p)) => {
                let t = fit_directions(p, mean, &self.align)?;
                (t, Shape::Directions(t.apply_directions(p)))
            }
            (Shape::Points(mean), Shape::Points(p)) => {
                let Some(&p0) = p.first() else {
                    return Err(HumanError::Empty { what: "points" });
                };
                let centred: Vec<Vector3<f64>> = p.iter().map(|q| q - p0).collect();
                let t = fit_points(&centred, mean, &self.align)?;
                (t, Shape::Points(t.apply_points(&centred)))
            }
            _ => return Err(self.wrong_kind()),
        };
        let b = self.pca.project(&self.features(&aligned)?)?;
        Ok((t, b))
    }

    /// A canonical chain shape placed on requested start and end joint positions
    /// (one per joint, in the links' joint order; §2.4): fitted by rotation and
    /// scale to the start and end link directions, then built out from the start
    /// base position with the start's link lengths. Returns the joint positions
    /// of every sample.
    pub fn place_chain(
        &self,
        canonical: &DirectionPath,
        start: &[Vector3<f64>],
        end: &[Vector3<f64>],
    ) -> Result<Vec<Vec<Vector3<f64>>>, HumanError> {
        self.place_chain_with(canonical, start, end, &self.align)
    }

    /// [`ShapeModel::place_chain`] under other alignment options (e.g. a
    /// bounded scale, [`AlignOptions::max_scale`]).
    pub fn place_chain_with(
        &self,
        canonical: &DirectionPath,
        start: &[Vector3<f64>],
        end: &[Vector3<f64>],
        align: &AlignOptions,
    ) -> Result<Vec<Vec<Vector3<f64>>>, HumanError> {
        let ShapeKind::Chain { links } = &self.kind else {
            return Err(self.wrong_kind());
        };
        let ends = [start.to_vec(), end.to_vec()];
        let dirs = DirectionPath::from_frames(&ends, links)?;
        let lengths = links.lengths(&ends[..1])?;
        let (_, placed) =
            fit_directions_to_endpoints(canonical, dirs.sample(0), dirs.sample(1), align)?;
        placed.to_frames(links, start[0], &lengths)
    }

    /// A canonical point shape placed exactly on a requested start and end (§2.4).
    pub fn place_points(
        &self,
        canonical: &[Vector3<f64>],
        start: &Vector3<f64>,
        end: &Vector3<f64>,
    ) -> Result<Vec<Vector3<f64>>, HumanError> {
        if !matches!(self.kind, ShapeKind::Points { .. }) {
            return Err(self.wrong_kind());
        }
        fit_points_to_endpoints(canonical, start, end, &self.align).map(|(_, p)| p)
    }
}

fn flatten(points: &[Vector3<f64>], dim: usize) -> Vec<f64> {
    points
        .iter()
        .flat_map(|p| p.iter().take(dim).copied().collect::<Vec<_>>())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::human::directions::path_distance;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Reaches of a 3-joint arm: the wrist on a bowed path from a common start
    /// to random ends, the elbow dropping with the bow, a random overall turn.
    fn arm_demos(rng: &mut ChaCha8Rng, count: usize) -> Vec<ChainDemo> {
        (0..count)
            .map(|k| {
                let end = Vector3::new(
                    rng.random_range(0.2..0.4),
                    rng.random_range(-0.2..0.2),
                    rng.random_range(-0.1..0.1),
                );
                let bow = rng.random_range(0.0..0.08);
                let frames = 15 + k % 5;
                let t: Vec<f64> = (0..frames).map(|i| i as f64 * 0.125).collect();
                let frames = t
                    .iter()
                    .map(|&ti| {
                        let tau = ti / t[t.len() - 1];
                        let s = tau * tau * (3.0 - 2.0 * tau);
                        let start = Vector3::new(0.25, -0.2, -0.2);
                        let wrist = start
                            + (end - start) * s
                            + Vector3::new(0.0, 0.0, bow * (std::f64::consts::PI * s).sin());
                        let elbow = Vector3::new(0.1, -0.25, -0.15 - bow * s);
                        vec![Vector3::zeros(), elbow, wrist]
                    })
                    .collect();
                ChainDemo {
                    id: format!("d{k}"),
                    joints: vec!["s".into(), "e".into(), "w".into()],
                    t,
                    frames,
                }
            })
            .collect()
    }

    #[test]
    fn chain_model_round_trip() {
        let mut rng = ChaCha8Rng::seed_from_u64(31);
        let demos = arm_demos(&mut rng, 12);
        let links = Links::chain(3).unwrap();
        let opts = ShapeOptions {
            samples: 20,
            components: Components::All,
            ..ShapeOptions::default()
        };
        let (model, training) = ShapeModel::fit_chains(&demos, &links, &opts).unwrap();
        model.validate().unwrap();
        assert_eq!(training.len(), 12);
        // All components: a demo's coefficients give back its aligned shape, and
        // placing that on the demo's own start and end gives back the demo.
        let demo = &demos[3];
        let raw = model.prepare_chain(demo).unwrap();
        let Shape::Directions(canonical) = model.shape(&training[3].coefficients).unwrap() else {
            panic!("not directions");
        };
        let aligned = training[3].transform.apply_directions(&raw);
        assert!(path_distance(&canonical, &aligned).unwrap() < 1e-9);
        let (t, b) = model.encode(&Shape::Directions(raw.clone())).unwrap();
        assert!((t.scale - training[3].transform.scale).abs() < 1e-7);
        for (x, y) in b.iter().zip(&training[3].coefficients) {
            assert!((x - y).abs() < 1e-6, "{b:?} {:?}", training[3].coefficients);
        }
        let last = demo.len() - 1;
        let placed = model
            .place_chain(&canonical, &demo.frames[0], &demo.frames[last])
            .unwrap();
        let back = DirectionPath::from_frames(&placed, &links).unwrap();
        assert!(path_distance(&back, &raw).unwrap() < 1e-6);
        // Serialises and reads back equal.
        let json = serde_json::to_string(&model).unwrap();
        let again: ShapeModel = serde_json::from_str(&json).unwrap();
        again.validate().unwrap();
        assert_eq!(again.pca, model.pca);
    }

    #[test]
    fn point_model_round_trip() {
        let mut rng = ChaCha8Rng::seed_from_u64(32);
        let demos: Vec<PointDemo> = (0..10)
            .map(|k| {
                let (ex, ey) = (rng.random_range(0.5..1.5), rng.random_range(-0.5..0.5));
                let bow = rng.random_range(-0.2..0.2);
                let t: Vec<f64> = (0..12).map(|i| f64::from(i) * 0.1).collect();
                let points = t
                    .iter()
                    .map(|&ti| {
                        let s = ti / 1.1;
                        Vector3::new(
                            ex * s - bow * ey * (3.0 * s).sin(),
                            ey * s + bow * (3.0 * s).sin(),
                            0.0,
                        )
                    })
                    .collect();
                PointDemo {
                    id: format!("p{k}"),
                    dim: 2,
                    t,
                    points,
                }
            })
            .collect();
        let opts = ShapeOptions {
            samples: 16,
            components: Components::All,
            ..ShapeOptions::default()
        };
        let (model, training) = ShapeModel::fit_points(&demos, &opts).unwrap();
        model.validate().unwrap();
        assert_eq!(model.align.rotation, RotationFreedom::AboutZ);
        let raw = model.prepare_points(&demos[2]).unwrap();
        let Shape::Points(canonical) = model.shape(&training[2].coefficients).unwrap() else {
            panic!("not points");
        };
        let placed = model.place_points(&canonical, &raw[0], &raw[15]).unwrap();
        for (a, b) in placed.iter().zip(&raw) {
            assert!((a - b).norm() < 1e-9, "{a} {b}");
        }
        assert!(model.prepare_chain(&arm_demos(&mut rng, 1)[0]).is_err());
    }
}
