//! Normalising what differs between bodies before the model sees a chain
//! demo, so that a model fitted on one person generates for another.
//!
//! With [`BodyOptions`] in [`FitOptions::body`], every chain demo the model
//! fits, is evaluated on or is asked about is first mapped into its person's
//! **body frame** (applied by [`HumanModel::fit`], by
//! [`eval::evaluate`] and by
//! [`cross_validate`](super::eval::cross_validate) to test demos and truth
//! alike):
//! - **origin** at the chain's base joint (the first joint of the chain, e.g.
//!   the shoulder) in the demo's first frame;
//! - **axes** (with [`BodyOptions::frame`] `(a, b)`): x along joint `a` → `b`
//!   (e.g. the left shoulder to the right one) made perpendicular to `up`, z
//!   along [`BodyOptions::up`] (the recording's vertical: `0,-1,0` for a camera
//!   whose y points down), y = z × x. Without a frame the recording's axes stay
//!   (a person turned differently in front of the camera then looks like a
//!   different movement);
//! - **size** ([`BodyOptions::scale`]): positions divided by the chain's
//!   length (the sum of its links' mean lengths, base to end effector, over
//!   the demo), so that constraints are fractions of the arm's reach;
//! - **handedness** ([`BodyOptions::mirror`]): x negated, so that a left arm is
//!   seen as a right one.
//!
//! Angles between link directions (the error measure in degrees) are the same
//! in both frames: a rotation, a reflection and a uniform scale preserve them.
//! The model's constraints, its base and its generated movements are in the
//! body frame.

use super::*;

/// How chain demos are normalised (see the [module documentation](self)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyOptions {
    /// Two joints whose direction (first to second) is the body's x axis,
    /// e.g. `("L_shoulder", "R_shoulder")`; `None`: keep the recording's axes.
    pub frame: Option<(String, String)>,
    /// The vertical of the recording, any length but not along the frame
    /// joints' direction. Default `(0, -1, 0)` (a camera with y down).
    pub up: [f64; 3],
    /// Divide positions by the chain's length.
    pub scale: bool,
    /// Negate x (after the frame): a left limb seen as a right one.
    pub mirror: bool,
}

impl Default for BodyOptions {
    fn default() -> Self {
        Self {
            frame: None,
            up: [0.0, -1.0, 0.0],
            scale: true,
            mirror: false,
        }
    }
}

impl BodyOptions {
    /// Checks the vertical.
    pub fn validate(&self) -> Result<(), ModelError> {
        let up = Vector3::from(self.up);
        if !(up.iter().all(|v| v.is_finite()) && up.norm() > 1e-9) {
            return Err(ModelError::BadOption {
                field: "body up",
                value: format!("{:?}", self.up),
                allowed: "a finite non-zero vector",
            });
        }
        Ok(())
    }

    /// `demo` in its body frame; `chain` the model's joints, base first, the
    /// end effector last, along one branch.
    pub fn normalise(&self, demo: &ChainDemo, chain: &[String]) -> Result<ChainDemo, ModelError> {
        self.validate()?;
        let bad = |problem: String| ModelError::BadRequest {
            problem: format!("body normalisation of demo `{}`: {problem}", demo.id),
        };
        let Some(first) = demo.frames.first() else {
            return Err(bad("it has no frames".into()));
        };
        let base_name = chain
            .first()
            .ok_or_else(|| bad("the chain has no joints".into()))?;
        let base = first[demo.joint_index(base_name)?];
        let rotation = match &self.frame {
            None => Rotation3::identity(),
            Some((a, b)) => {
                let (ia, ib) = (demo.joint_index(a)?, demo.joint_index(b)?);
                let up = Vector3::from(self.up).normalize();
                let across = first[ib] - first[ia];
                let x = across - up * up.dot(&across);
                if !(x.norm() > 1e-6 * across.norm().max(1e-12)) {
                    return Err(bad(format!(
                        "joints `{a}` → `{b}` are along the vertical {:?}, or at one place: no body frame (give other --body-frame joints or --up)",
                        self.up
                    )));
                }
                let x = x.normalize();
                let y = up.cross(&x);
                // Columns x, y, up: body → recording; its transpose maps back.
                Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[x, y, up]))
                    .inverse()
            }
        };
        let length = if self.scale {
            let idx = chain
                .iter()
                .map(|j| demo.joint_index(j).map_err(ModelError::from))
                .collect::<Result<Vec<_>, ModelError>>()?;
            let mut total = 0.0;
            for f in &demo.frames {
                total += idx
                    .windows(2)
                    .map(|w| (f[w[1]] - f[w[0]]).norm())
                    .sum::<f64>();
            }
            let mean = total / demo.frames.len() as f64;
            if !(mean > 0.0 && mean.is_finite()) {
                return Err(bad(format!("the chain {} has no length", chain.join(","))));
            }
            mean
        } else {
            1.0
        };
        let mirror = if self.mirror { -1.0 } else { 1.0 };
        let frames = demo
            .frames
            .iter()
            .map(|f| {
                f.iter()
                    .map(|p| {
                        let mut q = rotation * (p - base) / length;
                        q.x *= mirror;
                        q
                    })
                    .collect()
            })
            .collect();
        Ok(ChainDemo {
            frames,
            ..demo.clone()
        })
    }

    /// Every demo of a chain set normalised; point sets are refused.
    pub fn normalise_set(&self, set: &DemoSet, chain: &[String]) -> Result<DemoSet, ModelError> {
        match set {
            DemoSet::Chains(d) => Ok(DemoSet::Chains(
                d.iter()
                    .map(|d| self.normalise(d, chain))
                    .collect::<Result<_, _>>()?,
            )),
            DemoSet::Points(_) => Err(ModelError::BadRequest {
                problem: "body normalisation is for chain demos (a joint column), not points"
                    .into(),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arm(shift: Vector3<f64>, turn: f64, size: f64, mirror: bool) -> ChainDemo {
        let r = Rotation3::from_axis_angle(&Vector3::y_axis(), turn);
        let sx = if mirror { -1.0 } else { 1.0 };
        let joint = |x: f64, y: f64, z: f64| shift + r * (Vector3::new(sx * x, y, z) * size);
        let frames = (0..5)
            .map(|k| {
                let a = f64::from(k) * 0.2;
                vec![
                    joint(-0.35, 0.0, 0.0),
                    joint(0.0, 0.0, 0.0),
                    joint(0.05, 0.3, 0.05),
                    joint(0.1 + a * 0.2, 0.35 + a * 0.1, 0.3 - a * 0.1),
                ]
            })
            .collect();
        ChainDemo {
            id: "a".into(),
            joints: ["L", "R", "elbow", "wrist"].map(String::from).to_vec(),
            t: (0..5).map(f64::from).collect(),
            frames,
        }
    }

    #[test]
    fn a_turned_moved_bigger_or_mirrored_person_normalises_to_the_same_arm() {
        let chain = ["R", "elbow", "wrist"].map(String::from).to_vec();
        let opts = BodyOptions {
            frame: Some(("L".into(), "R".into())),
            ..BodyOptions::default()
        };
        let a = opts
            .normalise(&arm(Vector3::zeros(), 0.0, 1.0, false), &chain)
            .unwrap();
        // Turned about the vertical (y is down in the recording), moved, 20 %
        // bigger.
        let b = opts
            .normalise(&arm(Vector3::new(0.3, -0.1, 0.9), 0.6, 1.2, false), &chain)
            .unwrap();
        for (fa, fb) in a.frames.iter().zip(&b.frames) {
            for (p, q) in fa.iter().zip(fb) {
                assert!((p - q).norm() < 1e-12, "{p} vs {q}");
            }
        }
        // The base at the origin, the chain one unit long.
        assert!(a.frames[0][1].norm() < 1e-12);
        // A left arm (the same frame: left shoulder to right), mirrored, is
        // the right one.
        let left = BodyOptions {
            mirror: true,
            ..opts.clone()
        };
        let mut l = arm(Vector3::zeros(), 0.0, 1.0, true);
        l.joints = ["R", "L", "elbow", "wrist"].map(String::from).to_vec();
        let c = left
            .normalise(&l, &["L", "elbow", "wrist"].map(String::from))
            .unwrap();
        for (fa, fc) in a.frames.iter().zip(&c.frames) {
            for (p, q) in fa[1..].iter().zip(&fc[1..]) {
                assert!((p - q).norm() < 1e-12, "{p} vs {q}");
            }
        }
    }

    #[test]
    fn bad_frames_are_refused_with_the_demo_named() {
        let chain = ["R", "elbow", "wrist"].map(String::from).to_vec();
        let along = BodyOptions {
            frame: Some(("L".into(), "R".into())),
            up: [1.0, 0.0, 0.0],
            ..BodyOptions::default()
        };
        let e = along
            .normalise(&arm(Vector3::zeros(), 0.0, 1.0, false), &chain)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("demo `a`") && e.contains("along the vertical"),
            "{e}"
        );
        let missing = BodyOptions {
            frame: Some(("hip".into(), "R".into())),
            ..BodyOptions::default()
        };
        assert!(
            missing
                .normalise(&arm(Vector3::zeros(), 0.0, 1.0, false), &chain)
                .is_err()
        );
        let zero = BodyOptions {
            up: [0.0; 3],
            ..BodyOptions::default()
        };
        assert!(zero.validate().is_err());
    }
}
