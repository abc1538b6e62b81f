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
//!
//! # Spread start and end (an option; the default is as above)
//! With [`TableObstacleOptions::endpoints`] = [`Endpoints::Spread`] the start
//! and the end are drawn uniformly in the workspace (inset by the 1 cm edge
//! margin), again until they are at least `min_length_m` apart: movements of
//! every direction, length and place. "Left" and "right" are then those of the
//! movement seen from above (z up): the obstacle's across shift is toward the
//! right of start → end and the hand goes round on the left. For the nominal
//! movement (toward +y) right is +x and left −x, so the two modes agree. A
//! spread draw is also drawn again when the obstacle's disc leaves the
//! workspace. A short movement past a big obstacle can bring the obstacle
//! close to the start or the end: the hand then keeps at most 0.8 of the room
//! between the obstacle's rim and the nearer of them (instead of `c`), and a
//! draw with less than 1 cm to keep, or whose via point cannot be moved out
//! far enough, is drawn again.
//!
//! [`TableObstacleOptions::across`] says how far off the line the obstacle
//! stands: [`Across::Metres`] (the default, [`ACROSS_RANGE`] as above) or
//! [`Across::RadiusFraction`], a shift of `f·r` toward the right, `f` uniform
//! in a range: a person goes round an obstacle on the side away from its
//! offset, so `f ≥ 0` (e.g. `[0, 0.6]`) gives demos of obstacles up to about
//! half their radius off the line, all passed on the left (a slightly
//! negative lower end, as in the transfer learner's
//! `mimic_learner::transfer::human::spread_table_options`, puts an obstacle on the line
//! inside the demos' range rather than on its edge).
//!
//! The default options draw exactly the numbers they drew before these
//! options existed (the same random stream, used in the same order), so the
//! default data is unchanged.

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
/// The smallest start–end distance [`Endpoints::Spread`] allows, metres.
pub const SPREAD_MIN_LENGTH_RANGE: [f64; 2] = [0.05, 0.6];

/// Where the start and the end are.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Endpoints {
    /// Near [`NOMINAL_START`] and [`NOMINAL_END`] (jittered by
    /// [`ENDPOINT_JITTER_M`]). The default.
    #[default]
    Nominal,
    /// Uniform in the workspace (inset by 1 cm), at least `min_length_m` apart
    /// (in [`SPREAD_MIN_LENGTH_RANGE`]).
    Spread {
        /// The smallest start–end distance, metres.
        min_length_m: f64,
    },
}

/// How far the obstacle's centre is off the straight start–end line, toward
/// the right of start → end seen from above (the side the hand does not go
/// round; +x for the nominal movement).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Across {
    /// Uniform in `[min, max]` metres, within [−0.1, 0.1]. The default is
    /// [`ACROSS_RANGE`].
    Metres([f64; 2]),
    /// `f·r`, `f` uniform in `[min, max]`, within [−1, 1] (`r` the radius).
    RadiusFraction([f64; 2]),
}

impl Default for Across {
    fn default() -> Self {
        Self::Metres(ACROSS_RANGE)
    }
}

/// Distance the noise-free path keeps from the workspace's edge, metres.
const EDGE_MARGIN: f64 = 0.01;
/// Most attempts to draw one demo inside the workspace.
const MAX_TRIES: usize = 1000;
/// Samples of the dense path used to measure its closest approach.
const DENSE: usize = 400;
/// [`Endpoints::Spread`]: the share of the room between the obstacle's rim and
/// the nearer of start and end that the clearance may take.
const SQUEEZE: f64 = 0.8;
/// [`Endpoints::Spread`]: the smallest clearance a squeezed movement keeps,
/// metres (less room is drawn again).
const MIN_SQUEEZED_CLEARANCE: f64 = 0.01;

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
    /// Where the start and end are. Default [`Endpoints::Nominal`].
    pub endpoints: Endpoints,
    /// How far off the line the obstacle stands. Default
    /// [`Across::Metres`]`(`[`ACROSS_RANGE`]`)`.
    pub across: Across,
}

impl Default for TableObstacleOptions {
    fn default() -> Self {
        Self {
            count: 50,
            seed: 1,
            noise_m: 0.001,
            fps: 30.0,
            endpoints: Endpoints::Nominal,
            across: Across::default(),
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
        if let Endpoints::Spread { min_length_m } = self.endpoints
            && !(SPREAD_MIN_LENGTH_RANGE[0]..=SPREAD_MIN_LENGTH_RANGE[1]).contains(&min_length_m)
        {
            return Err(SynthError::BadOption {
                field: "endpoints.spread.min_length_m",
                value: min_length_m,
                allowed: "[0.05, 0.6] m",
            });
        }
        let (field, [lo, hi], limit, allowed) = match self.across {
            Across::Metres(r) => ("across.metres", r, 0.1, "[-0.1, 0.1] m with min <= max"),
            Across::RadiusFraction(r) => {
                ("across.radius_fraction", r, 1.0, "[-1, 1] with min <= max")
            }
        };
        for value in [lo, hi] {
            if !(value >= -limit && value <= limit && lo <= hi) {
                return Err(SynthError::BadOption {
                    field,
                    value,
                    allowed,
                });
            }
        }
        Ok(())
    }

    /// The line that labels a set made with these options as synthetic.
    /// (The default options give the line they gave before
    /// [`Self::endpoints`] and [`Self::across`] existed.)
    pub fn comment(&self) -> String {
        let mut line = format!(
            "SYNTHETIC DATA: generated by mimic-learner (synth::table), not recorded from a person: \
             planar obstacle avoidance on the table, minimum-jerk path round the obstacle at \
             radius + 4-6 cm, {} demos, seed {}, tracker noise {} m, {} frames/s, positions in m",
            self.count, self.seed, self.noise_m, self.fps
        );
        if let Endpoints::Spread { min_length_m } = self.endpoints {
            line.push_str(&format!(
                ", start and end spread over the workspace at least {min_length_m} m apart"
            ));
        }
        match self.across {
            Across::Metres(r) if r == ACROSS_RANGE => {}
            Across::Metres([lo, hi]) => {
                line.push_str(&format!(", obstacle {lo} to {hi} m off the line"));
            }
            Across::RadiusFraction([lo, hi]) => {
                line.push_str(&format!(
                    ", obstacle {lo} to {hi} radii off the line away from the side passed"
                ));
            }
        }
        line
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
/// The default options draw the same numbers in the same order as before
/// [`TableObstacleOptions::endpoints`] and [`TableObstacleOptions::across`]
/// existed.
fn draw(rng: &mut ChaCha8Rng, opts: &TableObstacleOptions) -> Result<Option<Drawn>, SynthError> {
    let jitter = |rng: &mut ChaCha8Rng, p: [f64; 2]| {
        [
            p[0] + ENDPOINT_JITTER_M * gauss(rng),
            p[1] + ENDPOINT_JITTER_M * gauss(rng),
        ]
    };
    let (start, end) = match opts.endpoints {
        Endpoints::Nominal => (v3(jitter(rng, NOMINAL_START)), v3(jitter(rng, NOMINAL_END))),
        Endpoints::Spread { .. } => {
            let xs = [WORKSPACE_X[0] + EDGE_MARGIN, WORKSPACE_X[1] - EDGE_MARGIN];
            let ys = [WORKSPACE_Y[0] + EDGE_MARGIN, WORKSPACE_Y[1] - EDGE_MARGIN];
            let start = [uniform(rng, xs), uniform(rng, ys)];
            let end = [uniform(rng, xs), uniform(rng, ys)];
            (v3(start), v3(end))
        }
    };
    let r = uniform(rng, RADIUS_RANGE);
    let p = uniform(rng, ALONG_RANGE);
    let s = match opts.across {
        Across::Metres(range) => uniform(rng, range),
        Across::RadiusFraction(range) => r * uniform(rng, range),
    };
    let c = uniform(rng, CLEARANCE_RANGE);
    let stretch = 1.0 + 0.05 * (2.0 * rng.random::<f64>() - 1.0);
    let a = (end - start).norm();
    if let Endpoints::Spread { min_length_m } = opts.endpoints
        && (a.is_nan() || a < min_length_m)
    {
        return Ok(None);
    }
    let along = (end - start) / a;
    // Across the line, to the right of start → end seen from above: toward +x
    // for the nominal movement (the detour goes the other way, to the left).
    let mut across = Vector3::new(along.y, -along.x, 0.0);
    if opts.endpoints == Endpoints::Nominal && across.x < 0.0 {
        across = -across;
    }
    let centre = start + along * (p * a) + across * s;
    let spread = matches!(opts.endpoints, Endpoints::Spread { .. });
    if spread && !inside([centre.x, centre.y], r) {
        return Ok(None);
    }
    let mut keep = r + c;
    if spread {
        // Squeezed between the obstacle and the start or end, the hand keeps
        // what room there is.
        let room = (start - centre).norm().min((end - centre).norm()) - r;
        if SQUEEZE * room < MIN_SQUEEZED_CLEARANCE {
            return Ok(None);
        }
        keep = r + c.min(SQUEEZE * room);
    }
    let mut offset = keep;
    let mut path = ViaPath::optimal(start, centre - across * offset, end)?;
    let mut short = keep - closest_approach(&path, centre);
    for _ in 0..30 {
        if short <= 1e-4 {
            break;
        }
        offset += short;
        path = ViaPath::optimal(start, centre - across * offset, end)?;
        short = keep - closest_approach(&path, centre);
    }
    if spread && short > 1e-4 {
        return Ok(None);
    }
    let dense_inside = (0..=DENSE).all(|i| {
        let q = path.at(i as f64 / DENSE as f64);
        inside([q.x, q.y], EDGE_MARGIN)
    });
    if !dense_inside {
        return Ok(None);
    }
    let duration = (0.9 + 1.0 * a) * stretch;
    let t = frame_times(duration, opts.fps);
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
            drawn = draw(&mut rng, opts)?;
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

    const FINGERPRINTS: [u64; 3] = [
        0xdc19_309e_fce0_46a1,
        0xc62e_d036_f860_978c,
        0x01b7_9b68_ae72_502d,
    ];

    /// FNV-1a over the bits of every number of a set, to pin the default data.
    fn fingerprint(demos: &[PointDemo], table: &ConstraintTable) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |v: f64| {
            for b in v.to_bits().to_le_bytes() {
                h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
            }
        };
        for d in demos {
            d.t.iter().for_each(|&t| eat(t));
            d.points.iter().for_each(|p| p.iter().for_each(|&v| eat(v)));
        }
        table.values.iter().flatten().for_each(|&v| eat(v));
        h
    }

    #[test]
    fn the_default_data_is_what_it_was_before_the_spread_options() {
        // The default options (and any with the default endpoints and across)
        // draw what they drew before `endpoints` and `across` existed: these
        // fingerprints were taken from the code before them.
        let (d, t) = table_obstacle_demos(&TableObstacleOptions::default()).expect("demos");
        let (td, tt) = table_obstacle_truth(&TableObstacleOptions::default()).expect("truth");
        let o = TableObstacleOptions {
            count: 300,
            noise_m: 0.005,
            seed: 9,
            ..TableObstacleOptions::default()
        };
        let (d9, t9) = table_obstacle_demos(&o).expect("demos");
        let got = [
            fingerprint(&d, &t),
            fingerprint(&td, &tt),
            fingerprint(&d9, &t9),
        ];
        eprintln!("fingerprints {got:#018x?}");
        assert_eq!(got, FINGERPRINTS);
        assert!(!TableObstacleOptions::default().comment().contains("spread"));
        // Option files written before them read as the defaults.
        let read: TableObstacleOptions =
            serde_json::from_str(r#"{"count": 7, "seed": 3}"#).expect("old options");
        assert_eq!(
            read,
            TableObstacleOptions {
                count: 7,
                seed: 3,
                ..TableObstacleOptions::default()
            }
        );
        let spread: TableObstacleOptions = serde_json::from_str(
            r#"{"endpoints": {"spread": {"min_length_m": 0.3}}, "across": {"radius_fraction": [0.0, 0.5]}}"#,
        )
        .expect("spread options");
        assert_eq!(spread.endpoints, Endpoints::Spread { min_length_m: 0.3 });
        assert_eq!(spread.across, Across::RadiusFraction([0.0, 0.5]));
    }

    fn spread() -> TableObstacleOptions {
        TableObstacleOptions {
            count: 300,
            seed: 4,
            endpoints: Endpoints::Spread { min_length_m: 0.22 },
            across: Across::RadiusFraction([0.0, 0.6]),
            ..TableObstacleOptions::default()
        }
    }

    #[test]
    fn spread_demos_cover_the_workspace_and_pass_left_of_the_line() {
        let o = spread();
        let (demos, table) = table_obstacle_truth(&o).expect("truth");
        assert_eq!(
            table_obstacle_truth(&o).expect("again"),
            (demos.clone(), table.clone())
        );
        let (noisy, _) = table_obstacle_demos(&o).expect("demos");
        assert!(o.comment().contains("spread") && o.comment().contains("radii"));
        let (mut lengths, mut headings, mut fractions) = (Vec::new(), Vec::new(), Vec::new());
        let mut squeezed = 0;
        for ((d, c), n) in demos.iter().zip(&table.values).zip(&noisy) {
            d.validate().expect("valid");
            for p in d.points.iter().chain(&n.points) {
                assert!(inside([p.x, p.y], 0.0), "{}: {p}", d.id);
            }
            assert!(inside([c[0], c[1]], c[2]), "{}: obstacle {c:?}", d.id);
            let (s, e) = (d.points[0], d.points[d.len() - 1]);
            let a = (e - s).norm();
            let along = (e - s) / a;
            // Left of start → end seen from above, and right.
            let left = Vector3::new(-along.y, along.x, 0.0);
            let to_c = Vector3::new(c[0], c[1], 0.0) - s;
            let p = to_c.dot(&along) / a;
            let f = -to_c.dot(&left) / c[2];
            assert!(a >= 0.22, "{}: length {a}", d.id);
            assert!((0.349..=0.651).contains(&p), "{}: along {p}", d.id);
            assert!((-1e-9..=0.6 + 1e-9).contains(&f), "{}: across {f} r", d.id);
            let at = d
                .points
                .iter()
                .min_by(|p, q| dist(p, c).total_cmp(&dist(q, c)))
                .expect("points");
            let centre = Vector3::new(c[0], c[1], 0.0);
            assert!(
                (at - centre).dot(&left) > 0.0,
                "{} passes on the right",
                d.id
            );
            let clearance = dist(at, c) - c[2];
            // The drawn clearance, or what room there is (at least 1 cm),
            // less a little for the samples beside the closest point.
            let room = dist(&s, c).min(dist(&e, c)) - c[2];
            assert!(
                clearance <= 0.065 && clearance >= (0.8 * room).min(0.04) - 0.005,
                "{}: clearance {clearance}, room {room}",
                d.id
            );
            if 0.8 * room < 0.04 {
                squeezed += 1;
            }
            lengths.push(a);
            headings.push(along.y.atan2(along.x));
            fractions.push(f);
        }
        let lo = lengths.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = lengths.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        eprintln!("spread lengths {lo:.3}..{hi:.3} m, {squeezed} of 300 squeezed");
        assert!(lo < 0.25 && hi > 0.6, "lengths {lo}..{hi}");
        // Every direction: each quarter turn has its share.
        for q in 0..4 {
            let a0 = -std::f64::consts::PI + f64::from(q) * std::f64::consts::FRAC_PI_2;
            let count = headings
                .iter()
                .filter(|&&h| h >= a0 && h < a0 + std::f64::consts::FRAC_PI_2)
                .count();
            assert!(count > 30, "quarter {q}: {count} of 300");
        }
        assert!(fractions.iter().any(|&f| f < 0.05) && fractions.iter().any(|&f| f > 0.55));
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
            (
                TableObstacleOptions {
                    endpoints: Endpoints::Spread { min_length_m: 0.9 },
                    ..Default::default()
                },
                "min_length_m",
            ),
            (
                TableObstacleOptions {
                    across: Across::RadiusFraction([0.5, 0.1]),
                    ..Default::default()
                },
                "across.radius_fraction",
            ),
            (
                TableObstacleOptions {
                    across: Across::Metres([0.0, f64::NAN]),
                    ..Default::default()
                },
                "across.metres",
            ),
        ] {
            let e = table_obstacle_demos(&o).expect_err("refused").to_string();
            assert!(e.contains(field), "{e}");
        }
    }
}
