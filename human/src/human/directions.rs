//! Step 3 of §2.3.1: a kinematic chain as direction vectors.
//!
//! A link joins a parent joint to a child joint; since its length is constant
//! only its direction carries information: the unit vector
//! `û = (p_child − p_parent) / |p_child − p_parent|`, in the recording's frame
//! (the paper's direction `(φ, θ)` of joint `j` relative to joint `j − 1`, as a
//! point on the unit sphere). A chain of `m` joints has `m − 1` links; the first
//! joint is the base and has no direction. [`Links`] also describes trees (a hand
//! with two fingers from one wrist). Going back needs the base position and the
//! link lengths.

use super::HumanError;
use nalgebra::Vector3;

/// The links of a kinematic chain or tree over joints `0..joints`: pairs
/// (parent, child). Joint 0 is the base; every other joint is the child of
/// exactly one link, whose parent is the base or the child of an earlier link.
///
/// Serialised as `{"joints": m, "pairs": [[parent, child], …]}`, checked again
/// when read back.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "LinksRepr", into = "LinksRepr")]
pub struct Links {
    joints: usize,
    pairs: Vec<(usize, usize)>,
}

/// The serialised form of [`Links`].
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct LinksRepr {
    joints: usize,
    pairs: Vec<[usize; 2]>,
}

impl From<Links> for LinksRepr {
    fn from(l: Links) -> Self {
        Self {
            joints: l.joints,
            pairs: l.pairs.iter().map(|&(p, c)| [p, c]).collect(),
        }
    }
}

impl TryFrom<LinksRepr> for Links {
    type Error = HumanError;

    fn try_from(r: LinksRepr) -> Result<Self, HumanError> {
        Self::new(
            r.joints,
            &r.pairs.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>(),
        )
    }
}

impl Links {
    /// The chain `0 → 1 → … → joints − 1` (`joints ≥ 2`).
    pub fn chain(joints: usize) -> Result<Self, HumanError> {
        Self::new(joints, &(1..joints).map(|j| (j - 1, j)).collect::<Vec<_>>())
    }

    /// A tree of `joints` joints from (parent, child) pairs in parent-before-child
    /// order (see the type's documentation).
    pub fn new(joints: usize, pairs: &[(usize, usize)]) -> Result<Self, HumanError> {
        if joints < 2 {
            return Err(HumanError::Mismatch {
                what: "joints of a chain",
                expected: 2,
                got: joints,
            });
        }
        if pairs.len() != joints - 1 {
            return Err(HumanError::Mismatch {
                what: "links (one per joint but the base)",
                expected: joints - 1,
                got: pairs.len(),
            });
        }
        let mut placed = vec![false; joints];
        placed[0] = true;
        for (link, &(parent, child)) in pairs.iter().enumerate() {
            let bad = |problem| HumanError::BadLink {
                link,
                parent,
                child,
                problem,
            };
            if parent >= joints || child >= joints {
                return Err(bad("joint index out of range"));
            }
            if !placed[parent] {
                return Err(bad(
                    "its parent is neither the base nor the child of an earlier link",
                ));
            }
            if placed[child] {
                return Err(bad(
                    "its child is already placed (the base, or a child of another link)",
                ));
            }
            placed[child] = true;
        }
        Ok(Self {
            joints,
            pairs: pairs.to_vec(),
        })
    }

    /// Number of joints.
    pub fn joints(&self) -> usize {
        self.joints
    }

    /// Number of links (`joints − 1`).
    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    /// Always false: a valid link list has at least one link.
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    /// The (parent, child) pairs.
    pub fn pairs(&self) -> &[(usize, usize)] {
        &self.pairs
    }

    /// Mean length of each link over `frames` (`frames[i][j]`: joint `j`).
    pub fn lengths(&self, frames: &[Vec<Vector3<f64>>]) -> Result<Vec<f64>, HumanError> {
        self.check_frames(frames)?;
        let n = frames.len() as f64;
        Ok(self
            .pairs
            .iter()
            .map(|&(p, c)| frames.iter().map(|f| (f[c] - f[p]).norm()).sum::<f64>() / n)
            .collect())
    }

    fn check_frames(&self, frames: &[Vec<Vector3<f64>>]) -> Result<(), HumanError> {
        if frames.is_empty() {
            return Err(HumanError::Empty { what: "frames" });
        }
        if let Some(f) = frames.iter().find(|f| f.len() != self.joints) {
            return Err(HumanError::Mismatch {
                what: "joints per frame",
                expected: self.joints,
                got: f.len(),
            });
        }
        Ok(())
    }
}

/// The angle between two unit vectors, radians in [0, π] (eq. 2:
/// `cos⁻¹(û · v̂)`, computed as `atan2(|û × v̂|, û · v̂)`, which is accurate for
/// small angles too).
pub fn angle_between(u: &Vector3<f64>, v: &Vector3<f64>) -> f64 {
    u.cross(v).norm().atan2(u.dot(v))
}

/// A path of direction vectors: `samples` time samples of `links` unit vectors
/// each (the paper's `W`), sample-major.
///
/// Serialised as `{"samples": n, "links": l, "dirs": [[x, y, z], …]}`; reading
/// one back re-checks and re-normalises the vectors.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "DirectionPathRepr", into = "DirectionPathRepr")]
pub struct DirectionPath {
    samples: usize,
    links: usize,
    dirs: Vec<Vector3<f64>>,
}

/// The serialised form of [`DirectionPath`].
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct DirectionPathRepr {
    samples: usize,
    links: usize,
    dirs: Vec<[f64; 3]>,
}

impl From<DirectionPath> for DirectionPathRepr {
    fn from(p: DirectionPath) -> Self {
        Self {
            samples: p.samples,
            links: p.links,
            dirs: p.dirs.iter().map(|d| [d.x, d.y, d.z]).collect(),
        }
    }
}

impl TryFrom<DirectionPathRepr> for DirectionPath {
    type Error = HumanError;

    fn try_from(r: DirectionPathRepr) -> Result<Self, HumanError> {
        Self::new(
            r.samples,
            r.links,
            r.dirs
                .iter()
                .map(|d| Vector3::new(d[0], d[1], d[2]))
                .collect(),
        )
    }
}

impl DirectionPath {
    /// A path from `dirs` (`samples · links` vectors, sample-major); every vector
    /// is normalised, and must be finite and non-zero.
    pub fn new(
        samples: usize,
        links: usize,
        mut dirs: Vec<Vector3<f64>>,
    ) -> Result<Self, HumanError> {
        if samples == 0 || links == 0 || dirs.len() != samples * links {
            return Err(HumanError::Mismatch {
                what: "direction vectors (samples × links)",
                expected: samples * links,
                got: dirs.len(),
            });
        }
        for (k, d) in dirs.iter_mut().enumerate() {
            let n = d.norm();
            if !(n.is_finite() && n > 0.0) {
                return Err(HumanError::NotFinite {
                    what: "direction vector length",
                    index: k,
                    value: n,
                });
            }
            *d /= n;
        }
        Ok(Self {
            samples,
            links,
            dirs,
        })
    }

    /// The directions of `links` in each frame (`frames[i][j]`: joint `j`).
    pub fn from_frames(frames: &[Vec<Vector3<f64>>], links: &Links) -> Result<Self, HumanError> {
        links.check_frames(frames)?;
        let mut dirs = Vec::with_capacity(frames.len() * links.len());
        for (i, f) in frames.iter().enumerate() {
            for (link, &(parent, child)) in links.pairs.iter().enumerate() {
                let d = f[child] - f[parent];
                let n = d.norm();
                if !(n > 0.0 && n.is_finite()) {
                    return Err(HumanError::ZeroLink {
                        sample: i,
                        link,
                        parent,
                        child,
                    });
                }
                dirs.push(d / n);
            }
        }
        Ok(Self {
            samples: frames.len(),
            links: links.len(),
            dirs,
        })
    }

    /// Joint positions again: the base at `base` in every sample, each link's
    /// child at its parent plus `lengths[link]` along the link's direction.
    pub fn to_frames(
        &self,
        links: &Links,
        base: Vector3<f64>,
        lengths: &[f64],
    ) -> Result<Vec<Vec<Vector3<f64>>>, HumanError> {
        if links.len() != self.links {
            return Err(HumanError::Mismatch {
                what: "links",
                expected: self.links,
                got: links.len(),
            });
        }
        if lengths.len() != self.links {
            return Err(HumanError::Mismatch {
                what: "link lengths",
                expected: self.links,
                got: lengths.len(),
            });
        }
        Ok((0..self.samples)
            .map(|i| {
                let mut f = vec![base; links.joints];
                for (link, &(parent, child)) in links.pairs.iter().enumerate() {
                    f[child] = f[parent] + self.get(i, link) * lengths[link];
                }
                f
            })
            .collect())
    }

    /// Number of time samples.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// Number of links per sample.
    pub fn links(&self) -> usize {
        self.links
    }

    /// Direction of link `link` at sample `sample` (panics when out of range, like
    /// slice indexing).
    pub fn get(&self, sample: usize, link: usize) -> Vector3<f64> {
        self.dirs[sample * self.links + link]
    }

    /// All links' directions at sample `sample`.
    pub fn sample(&self, sample: usize) -> &[Vector3<f64>] {
        &self.dirs[sample * self.links..(sample + 1) * self.links]
    }

    /// All vectors, sample-major.
    pub fn as_slice(&self) -> &[Vector3<f64>] {
        &self.dirs
    }

    /// The path made of samples `indices` (in that order); out-of-range indices
    /// are an error.
    pub fn select_samples(&self, indices: &[usize]) -> Result<Self, HumanError> {
        if let Some(&i) = indices.iter().find(|&&i| i >= self.samples) {
            return Err(HumanError::Mismatch {
                what: "sample index below the number of samples",
                expected: self.samples,
                got: i,
            });
        }
        if indices.is_empty() {
            return Err(HumanError::Empty { what: "samples" });
        }
        Ok(Self {
            samples: indices.len(),
            links: self.links,
            dirs: indices
                .iter()
                .flat_map(|&i| self.sample(i).iter().copied())
                .collect(),
        })
    }

    /// Every vector mapped through `f` (and re-normalised), the shape kept.
    pub fn map(&self, mut f: impl FnMut(usize, usize, &Vector3<f64>) -> Vector3<f64>) -> Self {
        let dirs = self
            .dirs
            .iter()
            .enumerate()
            .map(|(k, d)| f(k / self.links, k % self.links, d).normalize())
            .collect();
        Self {
            samples: self.samples,
            links: self.links,
            dirs,
        }
    }
}

/// Eq. 1: the mean angle between corresponding direction vectors of two paths of
/// the same shape, radians; `None` when the shapes differ.
pub fn path_distance(a: &DirectionPath, b: &DirectionPath) -> Option<f64> {
    if a.samples != b.samples || a.links != b.links {
        return None;
    }
    let sum: f64 = a
        .dirs
        .iter()
        .zip(&b.dirs)
        .map(|(u, v)| angle_between(u, v))
        .sum();
    Some(sum / a.dirs.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chain_round_trip() {
        let links = Links::chain(3).unwrap();
        let frames = vec![
            vec![
                Vector3::new(0.0, 0.0, 1.0),
                Vector3::new(0.3, 0.0, 1.0),
                Vector3::new(0.3, 0.0, 0.75),
            ],
            vec![
                Vector3::new(0.0, 0.0, 1.0),
                Vector3::new(0.0, 0.3, 1.0),
                Vector3::new(0.25, 0.3, 1.0),
            ],
        ];
        let w = DirectionPath::from_frames(&frames, &links).unwrap();
        assert_eq!((w.samples(), w.links()), (2, 2));
        assert_eq!(w.get(0, 1), Vector3::new(0.0, 0.0, -1.0));
        let lengths = links.lengths(&frames).unwrap();
        assert!((lengths[0] - 0.3).abs() < 1e-12 && (lengths[1] - 0.25).abs() < 1e-12);
        let back = w.to_frames(&links, frames[0][0], &lengths).unwrap();
        for (f, g) in frames.iter().zip(&back) {
            for (p, q) in f.iter().zip(g) {
                assert!((p - q).norm() < 1e-12);
            }
        }
        assert_eq!(path_distance(&w, &w), Some(0.0));
        let swapped = w.select_samples(&[1, 0]).unwrap();
        let d = path_distance(&w, &swapped).unwrap();
        assert!((d - std::f64::consts::FRAC_PI_2).abs() < 1e-12, "{d}");
    }

    #[test]
    fn trees_and_bad_links() {
        // A wrist (0) with two two-link fingers.
        let hand = Links::new(5, &[(0, 1), (1, 2), (0, 3), (3, 4)]).unwrap();
        assert_eq!(hand.len(), 4);
        assert!(Links::new(3, &[(0, 1), (2, 1)]).is_err());
        assert!(Links::new(3, &[(1, 2), (0, 1)]).is_err());
        assert!(Links::new(3, &[(0, 1), (1, 0)]).is_err());
        assert!(Links::new(3, &[(0, 1)]).is_err());
        let frames = vec![vec![Vector3::zeros(); 3]];
        assert_eq!(
            DirectionPath::from_frames(&frames, &Links::chain(3).unwrap()).unwrap_err(),
            HumanError::ZeroLink {
                sample: 0,
                link: 0,
                parent: 0,
                child: 1
            }
        );
    }

    #[test]
    fn small_angles_are_accurate() {
        let u = Vector3::new(1.0, 0.0, 0.0);
        let v = Vector3::new(1.0, 1e-9, 0.0).normalize();
        assert!((angle_between(&u, &v) - 1e-9).abs() < 1e-20);
    }
}
