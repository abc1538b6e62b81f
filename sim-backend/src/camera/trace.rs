//! Ray intersections with the scene, shared by the renderer and the fast mode so
//! that both see the same geometry.
//!
//! A ray is `origin + t·dir` with any non-zero `dir`; hits count for `t > T_MIN`.

use crate::scene::{Obstacle, Scene};

/// Smallest ray parameter that counts as a hit (keeps a ray from hitting the
/// surface it starts on).
pub(crate) const T_MIN: f64 = 1e-9;

/// Which surface of an obstacle a ray hits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Surface {
    /// The side, with the outward horizontal unit normal (nx, ny).
    Side(f64, f64),
    /// The top cap (normal +z).
    Top,
}

/// Nearest hit of the ray with obstacle `o` standing on a table at `table_z`:
/// (ray parameter, surface). The bottom cap lies on the table and is never hit.
pub(crate) fn hit_obstacle(
    o: &Obstacle,
    table_z: f64,
    origin: [f64; 3],
    dir: [f64; 3],
) -> Option<(f64, Surface)> {
    let top = table_z + o.height;
    let mut best: Option<(f64, Surface)> = None;
    // Side: |(origin + t dir).xy − centre|² = r².
    let a = dir[0] * dir[0] + dir[1] * dir[1];
    if a > 0.0 {
        let (ex, ey) = (origin[0] - o.x, origin[1] - o.y);
        let b = dir[0] * ex + dir[1] * ey;
        let c = ex * ex + ey * ey - o.radius * o.radius;
        let disc = b * b - a * c;
        if disc >= 0.0 {
            let sq = disc.sqrt();
            for t in [(-b - sq) / a, (-b + sq) / a] {
                let z = origin[2] + t * dir[2];
                if t > T_MIN && z >= table_z && z <= top {
                    let (px, py) = (origin[0] + t * dir[0], origin[1] + t * dir[1]);
                    let s = 1.0 / o.radius;
                    best = Some((t, Surface::Side((px - o.x) * s, (py - o.y) * s)));
                    break;
                }
            }
        }
    }
    if dir[2] != 0.0 {
        let t = (top - origin[2]) / dir[2];
        if t > T_MIN && best.is_none_or(|(tb, _)| t < tb) {
            let (px, py) = (origin[0] + t * dir[0], origin[1] + t * dir[1]);
            if o.footprint_contains(px, py) {
                best = Some((t, Surface::Top));
            }
        }
    }
    best
}

/// Ray parameter at which the ray hits the table top, if it does.
pub(crate) fn hit_table(scene: &Scene, origin: [f64; 3], dir: [f64; 3]) -> Option<f64> {
    if dir[2] == 0.0 {
        return None;
    }
    let t = (scene.table_z() - origin[2]) / dir[2];
    if !(t > T_MIN) {
        return None;
    }
    let (px, py) = (origin[0] + t * dir[0], origin[1] + t * dir[1]);
    scene.table_contains(px, py).then_some(t)
}

/// True when the open segment from `origin` to `origin + dir` hits an obstacle
/// or the table top before its end.
pub(crate) fn segment_blocked(scene: &Scene, origin: [f64; 3], dir: [f64; 3]) -> bool {
    const T_END: f64 = 1.0 - 1e-9;
    if hit_table(scene, origin, dir).is_some_and(|t| t < T_END) {
        return true;
    }
    scene
        .obstacles()
        .iter()
        .any(|o| hit_obstacle(o, scene.table_z(), origin, dir).is_some_and(|(t, _)| t < T_END))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cylinder_side_top_and_miss() {
        let o = Obstacle::new(1.0, 0.0, 0.1, 0.5);
        // Horizontal ray along +x at z = 0.25: hits the side at x = 0.9.
        let (t, s) = hit_obstacle(&o, 0.0, [0.0, 0.0, 0.25], [1.0, 0.0, 0.0]).unwrap();
        assert!((t - 0.9).abs() < 1e-12);
        let Surface::Side(nx, ny) = s else {
            panic!("{s:?}")
        };
        assert!((nx + 1.0).abs() < 1e-12 && ny.abs() < 1e-12);
        // Straight down onto the top.
        let (t, s) = hit_obstacle(&o, 0.0, [1.02, 0.0, 2.0], [0.0, 0.0, -1.0]).unwrap();
        assert!((t - 1.5).abs() < 1e-12);
        assert_eq!(s, Surface::Top);
        // Over the top, below the table, beside it, and away from it.
        assert!(hit_obstacle(&o, 0.0, [0.0, 0.0, 0.6], [1.0, 0.0, 0.0]).is_none());
        assert!(hit_obstacle(&o, 0.0, [0.0, 0.0, -0.1], [1.0, 0.0, 0.0]).is_none());
        assert!(hit_obstacle(&o, 0.0, [0.0, 0.2, 0.25], [1.0, 0.0, 0.0]).is_none());
        assert!(hit_obstacle(&o, 0.0, [0.0, 0.0, 0.25], [-1.0, 0.0, 0.0]).is_none());
        // A slanted ray that enters through the top rim region and hits the top.
        let (_, s) = hit_obstacle(&o, 0.0, [0.5, 0.0, 1.0], [0.5, 0.0, -0.5]).unwrap();
        assert_eq!(s, Surface::Top);
    }

    #[test]
    fn table_hits_only_on_the_top() {
        let scene = Scene::default();
        let t = hit_table(&scene, [0.6, 0.0, 1.0], [0.0, 0.0, -1.0]).unwrap();
        assert!((t - 1.0).abs() < 1e-12);
        assert!(hit_table(&scene, [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]).is_none());
        assert!(hit_table(&scene, [0.6, 0.0, 1.0], [0.0, 0.0, 1.0]).is_none());
        assert!(hit_table(&scene, [0.6, 0.0, 1.0], [1.0, 0.0, 0.0]).is_none());
    }
}
