//! The scene as the daemon publishes it on `<p>/scene` (a
//! [`SceneSample`]) and back: the daemon's initial sample from its `[scene]`
//! configuration, and the simulated scene a client rebuilds from a sample.

use mimic_shm_types::SceneSample;

use crate::scene::{Obstacle, Scene, SceneConfig};

/// The simulated scene a [`SceneSample`] describes, with the fixed parts
/// (table extent, marker colour) from `config`.
pub fn scene_from_sample(config: &SceneConfig, sample: &SceneSample) -> Option<Scene> {
    let mut c = config.clone();
    c.table_z = sample.table_z;
    c.workspace.corners = sample.workspace;
    c.marker.radius = sample.marker_radius;
    c.marker.offset = sample.marker_offset;
    c.obstacles = sample
        .obstacles()
        .iter()
        .map(|o| Obstacle {
            id: o.id,
            x: o.x,
            y: o.y,
            radius: o.radius,
            height: o.height,
        })
        .collect();
    Scene::new(&c).ok()
}

/// The daemon's initial scene from its `[scene]` configuration.
pub fn sample_from_config(config: &SceneConfig) -> SceneSample {
    let mut s = SceneSample::empty();
    s.table_z = config.table_z;
    s.workspace = config.workspace.corners;
    s.marker_radius = config.marker.radius;
    s.marker_offset = config.marker.offset;
    let n = config.obstacles.len().min(mimic_shm_types::MAX_OBSTACLES);
    for (dst, o) in s.obstacles.iter_mut().zip(&config.obstacles[..n]) {
        *dst = mimic_shm_types::Obstacle {
            id: o.id,
            x: o.x,
            y: o.y,
            radius: o.radius,
            height: o.height,
        };
    }
    s.count = n as u32;
    s
}
