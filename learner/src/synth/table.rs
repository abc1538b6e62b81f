//! **SYNTHETIC** planar obstacle avoidance on the table (paper §3.2.2, §3.3): a
//! human hand (a marker on it) moving in a plane parallel to the table, around a
//! cylindrical obstacle standing between the start and the end. These are not
//! recordings of a person: the ids are `synthetic-table-obstacle-<k>` and
//! [`TableObstacleOptions::comment`] is the label for the top of their files.
//!
//! # Model
//! Table-plane coordinates (x, y) in metres, the robot's base frame (x away from
//! the base, y left); the points are [`PointDemo`]s of dimension 2 (z = 0).
//! - Start N((0.65, −0.27), σ = 5 mm per axis), end N((0.65, 0.27), 5 mm): a
//!   reach of about 0.54 m across the workspace x 0.45–0.80, y −0.35–0.35.
//! - The obstacle, a cylinder of radius `r` uniform in [0.02, 0.07] m, stands at
//!   fraction `p` uniform in [0.35, 0.65] of the way along the straight line
//!   from start to end, shifted across the line by `s` uniform in
//!   [−0.015, 0.015] m: the straight line always cuts it.
//! - The hand goes round on one side, always the same one: toward −x (toward
//!   the robot's base; left in the default camera's image). It keeps
//!   `r + c` from the obstacle's centre, `c` uniform in [0.04, 0.06] m (a
//!   clearance that grows with the radius, as people leave more room round
//!   bigger things).
//! - The path is the minimum-jerk path (Flash & Hogan 1985, [`ViaPath`])
//!   through one via point beside the obstacle, at the via time of least jerk.
//!   The via point starts at `r + c` from the centre, perpendicular to the
//!   line; where the path passes closer (it can cut the corner when the
//!   obstacle is off the middle) the via point is moved out until the closest
//!   approach of the whole path is `r + c` (to 0.1 mm).
//! - Duration `(0.9 + 1.0·A/m)` s ± 5 % (uniform), A the start–end distance;
//!   tracked at [`TableObstacleOptions::fps`] (default 30 frames/s) from t = 0
//!   until the movement has ended: about 45 samples; times in seconds.
//! - Tracker noise: independent N(0, `noise_m`²) on x and y of every sample
//!   (default 1 mm), from a random stream of its own, so the noise can change
//!   without changing the movements. Noisy points are clamped into the
//!   workspace.
//!
//! A drawn movement whose noise-free path comes within 1 cm of the workspace's
//! edge is drawn again (the ranges above are chosen so that this is rare; the
//! check guards the invariant that every point is inside the workspace).
//!
//! Constraints per demo: `obstacle_x, obstacle_y, obstacle_r` (metres).

use super::minjerk::ViaPath;
use super::{SynthError, frame_times, gauss};
use crate::demos::{ConstraintTable, PointDemo};
use nalgebra::Vector3;
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The workspace the points stay in: x range, metres.
pub const WORKSPACE_X: [f64; 2] = [0.45, 0.80];
/// The workspace the points stay in: y range, metres.
pub const WORKSPACE_Y: [f64; 2] = [-0.35, 0.35];
/// Nominal start, metres.
pub const NOMINAL_START: [f64; 2] = [0.65, -0.27];
/// Nominal end, metres.
pub const NOMINAL_END: [f64; 2] = [0.65, 0.27];
/// Range of the obstacle radius, metres.
pub const RADIUS_RANGE: [f64; 2] = [0.02, 0.07];
/// Range of the obstacle's fraction of the way along the start–end line.
pub const ALONG_RANGE: [f64; 2] = [0.35, 0.65];
/// Range of the obstacle's shift across the line, metres (positive: toward +x).
pub const ACROSS_RANGE: [f64; 2] = [-0.015, 0.015];
/// Range of the clearance the hand keeps beyond the radius, metres.
pub const CLEARANCE_RANGE: [f64; 2] = [0.04, 0.06];
/// Standard deviation of the start and end jitter, metres per axis.
pub const ENDPOINT_JITTER_M: f64 = 0.005;
/// The constraint names, in column order.
pub const CONSTRAINT_NAMES: [&str; 3] = ["obstacle_x", "obstacle_y", "obstacle_r"];

/// Distance the noise-free path keeps from the workspace's edge, metres.
const EDGE_MARGIN: f64 = 0.01;
/// Most attempts to draw one demo inside the workspace.
const MAX_TRIES: usize = 1000;
/// Samples of the dense path used to measure its closest approach.
const DENSE: usize = 400;

/// What to generate.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TableObstacleOptions {
    /// Number of demos, 1..=100000. Default 50.
    pub count: usize,
    /// Seed of both random streams (movements, noise). Default 1.
    pub seed: u64,
    /// Tracker noise σ per axis, metres, in [0, 0.02]. Default 0.001.
    pub noise_m: f64,
    /// Tracker frame rate, frames/s, in [5, 1000]. Default 30.
    pub fps: f64,
}

impl Default for TableObstacleOptions {
    fn default() -> Self {
        Self {
            count: 50,
            seed: 1,
            noise_m: 0.001,
            fps: 30.0,
        }
    }
}

impl TableObstacleOptions {
    /// Checks the ranges documented on the fields.
    pub fn validate(&self) -> Result<(), SynthError> {
        if !(1..=100_000).contains(&self.count) {
            return Err(SynthError::BadOption {
                field: "count",
                value: self.count as f64,
                allowed: "1..=100000",
            });
        }
        if !(self.noise_m >= 0.0 && self.noise_m <= 0.02) {
            return Err(SynthError::BadOption {
                field: "noise_m",
                value: self.noise_m,
                allowed: "[0, 0.02] m",
            });
        }
        if !(self.fps >= 5.0 && self.fps <= 1000.0) {
            return Err(SynthError::BadOption {
                field: "fps",
                value: self.fps,
                allowed: "[5, 1000] frames/s",
            });
        }
        Ok(())
    }

    /// The line that labels a set made with these options as synthetic.
    pub fn comment(&self) -> String {
        format!(
            "SYNTHETIC DATA: generated by mimic-learner (synth::table), not recorded from a person: \
             planar obstacle avoidance on the table, minimum-jerk path round the obstacle at \
             radius + 4-6 cm, {} demos, seed {}, tracker noise {} m, {} frames/s, positions in m",
            self.count, self.seed, self.noise_m, self.fps
        )
    }
}

/// One drawn movement before noise.
struct Drawn {
    t: Vec<f64>,
    points: Vec<[f64; 2]>,
    obstacle: [f64; 3],
}

fn uniform(rng: &mut ChaCha8Rng, [a, b]: [f64; 2]) -> f64 {
    a + (b - a) * rng.random::<f64>()
}

fn v3([x, y]: [f64; 2]) -> Vector3<f64> {
    Vector3::new(x, y, 0.0)
}

fn inside(p: [f64; 2], margin: f64) -> bool {
    p[0] >= WORKSPACE_X[0] + margin
        && p[0] <= WORKSPACE_X[1] - margin
        && p[1] >= WORKSPACE_Y[0] + margin
        && p[1] <= WORKSPACE_Y[1] - margin
}

/// Smallest distance of the dense path from `c`.
fn closest_approach(path: &ViaPath, c: Vector3<f64>) -> f64 {
    (0..=DENSE)
        .map(|i| (path.at(i as f64 / DENSE as f64) - c).norm())
        .fold(f64::INFINITY, f64::min)
}

/// Draws one movement, or `None` when it leaves the workspace (drawn again).
fn draw(rng: &mut ChaCha8Rng, fps: f64) -> Result<Option<Drawn>, SynthError> {
    let jitter = |rng: &mut ChaCha8Rng, p: [f64; 2]| {
        [
            p[0] + ENDPOINT_JITTER_M * gauss(rng),
            p[1] + ENDPOINT_JITTER_M * gauss(rng),
        ]
    };
    let start = v3(jitter(rng, NOMINAL_START));
    let end = v3(jitter(rng, NOMINAL_END));
    let r = uniform(rng, RADIUS_RANGE);
    let p = uniform(rng, ALONG_RANGE);
    let s = uniform(rng, ACROSS_RANGE);
    let c = uniform(rng, CLEARANCE_RANGE);
    let stretch = 1.0 + 0.05 * (2.0 * rng.random::<f64>() - 1.0);
    let a = (end - start).norm();
    let along = (end - start) / a;
    // Across the line, toward +x (the detour goes the other way, toward −x).
    let mut across = Vector3::new(along.y, -along.x, 0.0);
    if across.x < 0.0 {
        across = -across;
    }
    let centre = start + along * (p * a) + across * s;
    let keep = r + c;
    let mut offset = keep;
    let mut path = ViaPath::optimal(start, centre - across * offset, end)?;
    for _ in 0..30 {
        let short = keep - closest_approach(&path, centre);
        if short <= 1e-4 {
            break;
        }
        offset += short;
        path = ViaPath::optimal(start, centre - across * offset, end)?;
    }
    let dense_inside = (0..=DENSE).all(|i| {
        let q = path.at(i as f64 / DENSE as f64);
        inside([q.x, q.y], EDGE_MARGIN)
    });
    if !dense_inside {
        return Ok(None);
    }
    let duration = (0.9 + 1.0 * a) * stretch;
    let t = frame_times(duration, fps);
    let points = t
        .iter()
        .map(|&ti| {
            let q = path.at(ti / duration);
            [q.x, q.y]
        })
        .collect();
    Ok(Some(Drawn {
        t,
        points,
        obstacle: [centre.x, centre.y, r],
    }))
}

/// The noise-free demos and their constraints (see the
/// [module documentation](self)); `opts.noise_m` is ignored.
pub fn table_obstacle_truth(
    opts: &TableObstacleOptions,
) -> Result<(Vec<PointDemo>, ConstraintTable), SynthError> {
    generate(opts, false)
}

/// The demos with tracker noise and their constraints (see the
/// [module documentation](self)). Deterministic: the same options give the
/// same demos.
pub fn table_obstacle_demos(
    opts: &TableObstacleOptions,
) -> Result<(Vec<PointDemo>, ConstraintTable), SynthError> {
    generate(opts, true)
}

fn generate(
    opts: &TableObstacleOptions,
    noisy: bool,
) -> Result<(Vec<PointDemo>, ConstraintTable), SynthError> {
    opts.validate()?;
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let mut noise = ChaCha8Rng::seed_from_u64(opts.seed);
    noise.set_stream(1);
    let sigma = if noisy { opts.noise_m } else { 0.0 };
    let width = opts.count.to_string().len().max(3);
    let mut demos = Vec::with_capacity(opts.count);
    let mut ids = Vec::with_capacity(opts.count);
    let mut values = Vec::with_capacity(opts.count);
    for k in 0..opts.count {
        let mut drawn = None;
        for _ in 0..MAX_TRIES {
            drawn = draw(&mut rng, opts.fps)?;
            if drawn.is_some() {
                break;
            }
        }
        let Some(d) = drawn else {
            return Err(SynthError::Model {
                problem: format!(
                    "no table obstacle movement inside the workspace in {MAX_TRIES} attempts"
                ),
            });
        };
        let id = format!("synthetic-table-obstacle-{k:0width$}");
        let points = d
            .points
            .iter()
            .map(|&[x, y]| {
                let (nx, ny) = if sigma > 0.0 {
                    (sigma * gauss(&mut noise), sigma * gauss(&mut noise))
                } else {
                    (0.0, 0.0)
                };
                Vector3::new(
                    (x + nx).clamp(WORKSPACE_X[0], WORKSPACE_X[1]),
                    (y + ny).clamp(WORKSPACE_Y[0], WORKSPACE_Y[1]),
                    0.0,
                )
            })
            .collect();
        demos.push(PointDemo {
            id: id.clone(),
            dim: 2,
            t: d.t,
            points,
        });
        ids.push(id);
        values.push(d.obstacle.to_vec());
    }
    Ok((
        demos,
        ConstraintTable {
            names: CONSTRAINT_NAMES.iter().map(|n| (*n).to_owned()).collect(),
            ids,
            values,
            source: format!("synthetic table obstacle set (seed {})", opts.seed),
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dist(p: &Vector3<f64>, c: &[f64]) -> f64 {
        (p.x - c[0]).hypot(p.y - c[1])
    }

    #[test]
    fn seeded_and_deterministic() {
        let o = TableObstacleOptions::default();
        let a = table_obstacle_demos(&o).expect("demos");
        let b = table_obstacle_demos(&o).expect("demos");
        assert_eq!(a, b);
        let c = table_obstacle_demos(&TableObstacleOptions { seed: 2, ..o }).expect("demos");
        assert_ne!(a.0[0].points, c.0[0].points);
        // The noise has a stream of its own: the movements do not change with it.
        let truth = table_obstacle_truth(&o).expect("truth");
        assert_eq!(truth.1, a.1);
        let worst =
            a.0.iter()
                .zip(&truth.0)
                .flat_map(|(n, t)| n.points.iter().zip(&t.points).map(|(p, q)| (p - q).norm()));
        let worst = worst.fold(0.0, f64::max);
        assert!(worst > 0.0 && worst < 0.006, "noise {worst}");
        assert_eq!(a.0.len(), 50);
        assert_eq!(a.0[7].id, "synthetic-table-obstacle-007");
        assert_eq!(a.1.names, CONSTRAINT_NAMES);
        for d in &a.0 {
            d.validate().expect("valid demo");
            assert_eq!(d.dim, 2);
            assert!((30..=60).contains(&d.len()), "{} samples", d.len());
        }
    }

    #[test]
    fn keeps_a_clearance_growing_with_the_radius_on_one_side() {
        let (demos, table) = table_obstacle_truth(&TableObstacleOptions {
            count: 200,
            ..TableObstacleOptions::default()
        })
        .expect("truth");
        let mut small = Vec::new();
        let mut big = Vec::new();
        for (d, c) in demos.iter().zip(&table.values) {
            let r = c[2];
            assert!((RADIUS_RANGE[0]..=RADIUS_RANGE[1]).contains(&r));
            let closest = d
                .points
                .iter()
                .map(|p| dist(p, c))
                .fold(f64::INFINITY, f64::min);
            let clearance = closest - r;
            // The sampled path keeps at least the drawn clearance, less a little
            // for the samples falling beside the closest point.
            assert!(
                (0.035..=0.065).contains(&clearance),
                "{}: clearance {clearance}",
                d.id
            );
            // Always round the −x side.
            let at = d
                .points
                .iter()
                .min_by(|p, q| dist(p, c).total_cmp(&dist(q, c)))
                .expect("points");
            assert!(at.x < c[0], "{} passes on the +x side", d.id);
            if r < 0.035 {
                small.push(closest);
            } else if r > 0.055 {
                big.push(closest);
            }
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        assert!(
            mean(&big) > mean(&small) + 0.02,
            "{} vs {}",
            mean(&big),
            mean(&small)
        );
    }

    #[test]
    fn every_point_is_inside_the_workspace() {
        let (demos, table) = table_obstacle_demos(&TableObstacleOptions {
            count: 300,
            noise_m: 0.005,
            seed: 9,
            ..TableObstacleOptions::default()
        })
        .expect("demos");
        for d in &demos {
            for p in &d.points {
                assert!(inside([p.x, p.y], 0.0), "{}: {p}", d.id);
            }
            let (s, e) = (d.points[0], d.points[d.len() - 1]);
            assert!(dist(&s, &NOMINAL_START) < 0.03 && dist(&e, &NOMINAL_END) < 0.03);
        }
        for c in &table.values {
            assert!(
                inside([c[0], c[1]], c[2]),
                "obstacle {c:?} not on the workspace"
            );
        }
    }

    #[test]
    fn bad_options_are_refused_by_name() {
        for (o, field) in [
            (
                TableObstacleOptions {
                    count: 0,
                    ..Default::default()
                },
                "count",
            ),
            (
                TableObstacleOptions {
                    noise_m: f64::NAN,
                    ..Default::default()
                },
                "noise_m",
            ),
            (
                TableObstacleOptions {
                    fps: 1.0,
                    ..Default::default()
                },
                "fps",
            ),
        ] {
            let e = table_obstacle_demos(&o).expect_err("refused").to_string();
            assert!(e.contains(field), "{e}");
        }
    }
}
