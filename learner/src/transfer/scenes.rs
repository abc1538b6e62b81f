//! Scene sets drawn from a seed, for an honest evaluation and a demo that
//! shows what the evaluation measures: obstacle constraints whose start and
//! end lie anywhere in the workspace (at least [`SceneSetOptions::min_length_m`]
//! apart), the obstacle on either side of the start→end line, radii in a
//! range. Settings are chosen on some seeds and reported on others
//! (EVALUATION.md says which).
//!
//! # How a constraint is drawn
//! - Start and end uniform in the workspace shrunk by
//!   [`SceneSetOptions::edge_margin_m`], redrawn until they are at least
//!   `min_length_m` apart.
//! - The obstacle's radius uniform in [`SceneSetOptions::radius_m`]; its centre
//!   at a fraction uniform in [`SceneSetOptions::along`] of the way from start
//!   to end, and across the line by up to [`SceneSetOptions::across_of_radius`]
//!   of its radius, the side drawn at random, so the straight line always cuts
//!   it and a person goes round it on the side away from the offset.
//! - Redrawn when the obstacle comes within [`SceneSetOptions::endpoint_gap_m`]
//!   of the start or the end, or when the room a person leaves beside it on the
//!   passing side (radius plus [`SceneSetOptions::pass_room_m`]) leaves the
//!   workspace.
//!
//! Deterministic for a seed; the constraints are in the order drawn (not
//! sorted so that neighbours are close: every constraint may be far from the
//! last).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use mimic_sim::Workspace;

use super::robot::TableObstacle;
use super::scenario::{Constraint, LineFrame};

/// How a scene set is drawn (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SceneSetOptions {
    /// Constraints in a set. Default 8.
    pub constraints: usize,
    /// Smallest start-end distance, metres. Default 0.22.
    pub min_length_m: f64,
    /// Range of the obstacle radius, metres. Default [0.02, 0.05].
    pub radius_m: [f64; 2],
    /// Range of the obstacle centre's fraction of the way along the line.
    /// Default [0.35, 0.65].
    pub along: [f64; 2],
    /// Largest offset of the centre across the line, as a fraction of the
    /// radius (either side). Default 0.5.
    pub across_of_radius: f64,
    /// Start and end keep this far inside the workspace's edge, metres.
    /// Default 0.02.
    pub edge_margin_m: f64,
    /// Smallest gap between the obstacle's rim and the start or end, metres.
    /// Default 0.04.
    pub endpoint_gap_m: f64,
    /// Room a person leaves beside the obstacle on the passing side, beyond
    /// its radius, that must stay inside the workspace, metres. Default 0.07
    /// (the synthetic person's clearance is 0.04-0.06 m).
    pub pass_room_m: f64,
}

impl Default for SceneSetOptions {
    fn default() -> Self {
        Self {
            constraints: 8,
            min_length_m: 0.22,
            radius_m: [0.02, 0.05],
            along: [0.35, 0.65],
            across_of_radius: 0.5,
            edge_margin_m: 0.02,
            endpoint_gap_m: 0.04,
            pass_room_m: 0.07,
        }
    }
}

/// Draws that may be rejected before a set is given up (a workspace too small
/// for the options).
const MAX_DRAWS: usize = 100_000;

/// The options cannot give a scene in this workspace.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("no scene fits: {0}")]
pub struct SceneSetError(pub String);

impl SceneSetOptions {
    /// Checks the ranges, naming the first bad field.
    pub fn validate(&self) -> Result<(), SceneSetError> {
        let bad = |what: String| Err(SceneSetError(what));
        if !(1..=10_000).contains(&self.constraints) {
            return bad(format!(
                "constraints = {} is not in 1..=10000",
                self.constraints
            ));
        }
        let ranges = [("radius_m", self.radius_m), ("along", self.along)];
        for (name, r) in ranges {
            if !(r[0].is_finite() && r[1].is_finite() && r[0] > 0.0 && r[0] <= r[1]) {
                return bad(format!("{name} = {r:?} is not a positive range"));
            }
        }
        if self.along[1] >= 1.0 {
            return bad(format!("along = {:?} must stay below 1", self.along));
        }
        for (name, v) in [
            ("min_length_m", self.min_length_m),
            ("across_of_radius", self.across_of_radius),
            ("edge_margin_m", self.edge_margin_m),
            ("endpoint_gap_m", self.endpoint_gap_m),
            ("pass_room_m", self.pass_room_m),
        ] {
            if !(v.is_finite() && (0.0..=10.0).contains(&v)) {
                return bad(format!("{name} = {v} is not in [0, 10]"));
            }
        }
        Ok(())
    }
}

/// Whether `p` lies in the workspace at least `margin` from each of its
/// edges.
fn inside(workspace: &Workspace, p: [f64; 2], margin: f64) -> bool {
    if !workspace.contains(p[0], p[1]) {
        return false;
    }
    let c = &workspace.corners;
    (0..4).all(|i| {
        let (a, b) = (c[i], c[(i + 1) % 4]);
        super::reward::point_segment_distance(p, a, b) >= margin
    })
}

fn uniform(rng: &mut ChaCha8Rng, r: [f64; 2]) -> f64 {
    r[0] + (r[1] - r[0]) * rng.random::<f64>()
}

/// Draws one constraint (see the [module docs](self)).
fn draw_one(
    rng: &mut ChaCha8Rng,
    workspace: &Workspace,
    o: &SceneSetOptions,
) -> Option<Constraint> {
    let xs = workspace.corners.map(|p| p[0]);
    let ys = workspace.corners.map(|p| p[1]);
    let lo = |v: [f64; 4]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = |v: [f64; 4]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (bx, by) = ([lo(xs), hi(xs)], [lo(ys), hi(ys)]);
    let point = |rng: &mut ChaCha8Rng| [uniform(rng, bx), uniform(rng, by)];
    let start = point(rng);
    let end = point(rng);
    if !(inside(workspace, start, o.edge_margin_m) && inside(workspace, end, o.edge_margin_m)) {
        return None;
    }
    let frame = LineFrame::new(start, end)?;
    if frame.length() < o.min_length_m {
        return None;
    }
    let radius = uniform(rng, o.radius_m);
    let along = uniform(rng, o.along);
    let side = if rng.random::<bool>() { 1.0 } else { -1.0 };
    let across = side * o.across_of_radius * radius * rng.random::<f64>();
    let center = frame.from_frame([along, across / frame.length()]);
    let dist = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    if dist(center, start) < radius + o.endpoint_gap_m
        || dist(center, end) < radius + o.endpoint_gap_m
    {
        return None;
    }
    // The person passes on the side away from the offset (the other side
    // when the offset is 0: either is checked then).
    let room = (radius + o.pass_room_m) / frame.length();
    let pass_sides: &[f64] = if across == 0.0 {
        &[1.0, -1.0]
    } else {
        &[-side]
    };
    let fits = pass_sides.iter().all(|&s| {
        let beside = frame.from_frame([along, across / frame.length() + s * room]);
        inside(workspace, beside, 0.0)
    });
    if !fits || !inside(workspace, center, 0.0) {
        return None;
    }
    Some(Constraint {
        name: String::new(),
        start,
        end,
        obstacle: Some(TableObstacle { center, radius }),
        source: 0,
        demo: None,
    })
}

/// A scene set of `options.constraints` obstacle constraints in `workspace`,
/// drawn from `seed` (all with human source 0). Errors when the options do
/// not fit the workspace.
pub fn draw_scene_set(
    seed: u64,
    workspace: &Workspace,
    options: &SceneSetOptions,
) -> Result<Vec<Constraint>, SceneSetError> {
    options.validate()?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(options.constraints);
    let mut draws = 0;
    while out.len() < options.constraints {
        draws += 1;
        if draws > MAX_DRAWS {
            return Err(SceneSetError(format!(
                "{draws} draws gave {} of {} constraints; the workspace {:?} is too small for {options:?}",
                out.len(),
                options.constraints,
                workspace.corners
            )));
        }
        if let Some(mut c) = draw_one(&mut rng, workspace, options)
            && let Some(o) = c.obstacle
        {
            c.name = format!(
                "s{seed}-{}: ({:.3}, {:.3})->({:.3}, {:.3}), r={:.0} mm",
                out.len(),
                c.start[0],
                c.start[1],
                c.end[0],
                c.end[1],
                o.radius * 1000.0
            );
            out.push(c);
        }
    }
    Ok(out)
}

/// The shapes of [`shape_set`]: handwriting-like paths in the frame of the
/// start→end line (along, across, over the line's length, `s` from 0 to 1),
/// as in the paper's Fig. 13 (a 2-D human path with start and end
/// constraints only). Each needs at most the 5 lowest DCT frequencies per
/// axis (the paper's 5 + 5 coefficients) to be drawn within the Hausdorff
/// tolerance, so each is within reach of the robot's representation; which
/// need more is measured in EVALUATION.md.
pub const SHAPES: [&str; 8] = [
    "bow", "s-curve", "wave", "arc", "curl", "hook", "dip", "swash",
];

/// Point `s` in 0..=1 of shape `k` of [`SHAPES`], in the line's frame.
fn shape_point(k: usize, s: f64) -> [f64; 2] {
    use std::f64::consts::PI;
    match k % SHAPES.len() {
        0 => [s, 0.25 * (PI * s).sin()],
        1 => [s, 0.18 * (2.0 * PI * s).sin()],
        2 => [s, 0.1 * (3.0 * PI * s).sin()],
        3 => [0.5 - 0.5 * (PI * s).cos(), 0.35 * (PI * s).sin()],
        4 => [
            s - 0.12 * (2.0 * PI * s).sin(),
            0.16 * (1.0 - (2.0 * PI * s).cos()),
        ],
        5 => [s + 0.12 * (PI * s).sin(), -0.22 * (PI * s * s).sin()],
        6 => [s, -0.2 * (PI * s).sin().powi(3)],
        _ => [s, 0.15 * (PI * s).sin() + 0.08 * (3.0 * PI * s).sin()],
    }
}

/// A set of `count` shape-imitation constraints (start and end only, no
/// obstacle), each with its human path: shape `k % 8` of [`SHAPES`] drawn
/// between a start and end drawn from `seed` as in [`draw_scene_set`]
/// (anywhere in the workspace, at least `min_length_m` apart, with room for
/// the shape's bulge), timed by a minimum-jerk profile over 2 s and sampled
/// at 60 Hz: the paths as a person's hand would be tracked, in table metres.
/// Constraint `k` has human source `k` (one path each).
pub fn shape_set(
    seed: u64,
    workspace: &Workspace,
    count: usize,
    min_length_m: f64,
) -> Result<(Vec<Constraint>, Vec<mimic_human::demos::PointDemo>), SceneSetError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5A_A9E5);
    let xs = workspace.corners.map(|p| p[0]);
    let ys = workspace.corners.map(|p| p[1]);
    let lo = |v: [f64; 4]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = |v: [f64; 4]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (bx, by) = ([lo(xs), hi(xs)], [lo(ys), hi(ys)]);
    let samples = 121;
    let mut constraints = Vec::with_capacity(count);
    let mut demos = Vec::with_capacity(count);
    let mut draws = 0;
    while constraints.len() < count {
        draws += 1;
        if draws > MAX_DRAWS {
            return Err(SceneSetError(format!(
                "{draws} draws gave {} of {count} shapes in the workspace {:?}",
                constraints.len(),
                workspace.corners
            )));
        }
        let k = constraints.len();
        let start = [uniform(&mut rng, bx), uniform(&mut rng, by)];
        let end = [uniform(&mut rng, bx), uniform(&mut rng, by)];
        let Some(frame) = LineFrame::new(start, end) else {
            continue;
        };
        if frame.length() < min_length_m {
            continue;
        }
        let points: Vec<[f64; 2]> = (0..samples)
            .map(|i| {
                let tau = i as f64 / (samples - 1) as f64;
                let s = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau);
                frame.from_frame(shape_point(k, s))
            })
            .collect();
        if !points.iter().all(|&p| inside(workspace, p, 0.015)) {
            continue;
        }
        let id = format!("shape-{}-{k}", SHAPES[k % SHAPES.len()]);
        demos.push(mimic_human::demos::PointDemo {
            id: id.clone(),
            dim: 2,
            t: (0..samples)
                .map(|i| 2.0 * i as f64 / (samples - 1) as f64)
                .collect(),
            points: points
                .iter()
                .map(|p| nalgebra::Vector3::new(p[0], p[1], 0.0))
                .collect(),
        });
        constraints.push(Constraint {
            name: format!(
                "{id}: ({:.3}, {:.3})->({:.3}, {:.3})",
                start[0], start[1], end[0], end[1]
            ),
            start,
            end,
            obstacle: None,
            source: k,
            demo: Some(0),
        });
    }
    Ok((constraints, demos))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scene_set_keeps_every_rule_and_is_deterministic() {
        let ws = Workspace::default();
        let o = SceneSetOptions::default();
        let mut sides = [0_usize; 2];
        for seed in 0..50 {
            let set = draw_scene_set(seed, &ws, &o).expect("set");
            assert_eq!(set, draw_scene_set(seed, &ws, &o).expect("again"));
            assert_eq!(set.len(), o.constraints);
            for c in &set {
                let f = c.frame().expect("frame");
                assert!(f.length() >= o.min_length_m, "{c:?}");
                let ob = c.obstacle.expect("obstacle");
                assert!((o.radius_m[0]..=o.radius_m[1]).contains(&ob.radius));
                let v = c.vector();
                assert!((o.along[0]..=o.along[1]).contains(&v[0]), "{v:?}");
                assert!(v[1].abs() * f.length() <= o.across_of_radius * ob.radius + 1e-12);
                sides[usize::from(v[1] > 0.0)] += 1;
                for p in [c.start, c.end] {
                    assert!(ws.contains(p[0], p[1]));
                    let d = (p[0] - ob.center[0]).hypot(p[1] - ob.center[1]);
                    assert!(d >= ob.radius + o.endpoint_gap_m);
                }
            }
        }
        assert!(
            sides[0] > 100 && sides[1] > 100,
            "both sides drawn: {sides:?}"
        );
        assert_ne!(
            draw_scene_set(1, &ws, &o).expect("1"),
            draw_scene_set(2, &ws, &o).expect("2")
        );
    }

    #[test]
    fn a_shape_set_starts_and_ends_on_its_constraints_inside_the_workspace() {
        let ws = Workspace::default();
        let (cs, demos) = shape_set(3, &ws, 8, 0.22).expect("shapes");
        assert_eq!((cs.len(), demos.len()), (8, 8));
        for (c, d) in cs.iter().zip(&demos) {
            let (a, b) = (d.points[0], d.points[d.points.len() - 1]);
            assert!((a.x - c.start[0]).hypot(a.y - c.start[1]) < 1e-12);
            assert!((b.x - c.end[0]).hypot(b.y - c.end[1]) < 1e-12);
            assert!(d.points.iter().all(|p| ws.contains(p.x, p.y)));
            assert!(c.obstacle.is_none());
        }
        assert_eq!(shape_set(3, &ws, 8, 0.22).expect("again").0, cs);
    }

    #[test]
    fn options_that_cannot_fit_say_so() {
        let ws = Workspace::default();
        let o = SceneSetOptions {
            min_length_m: 5.0,
            ..SceneSetOptions::default()
        };
        let err = draw_scene_set(1, &ws, &o)
            .expect_err("too long")
            .to_string();
        assert!(err.contains("too small"), "{err}");
        let bad = SceneSetOptions {
            radius_m: [0.05, 0.02],
            ..SceneSetOptions::default()
        };
        assert!(bad.validate().expect_err("range").0.contains("radius_m"));
    }
}
