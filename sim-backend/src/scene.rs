//! The robot's workspace scene: the table, the workspace the arm reaches on it,
//! the obstacles standing on it and the coloured marker above the gripper.
//!
//! Units: metres, base frame of the robot (z up, origin on the floor at the base).
//! The table top is the horizontal rectangle `table_x × table_y` at height
//! `table_z`; it should be the same height as [`crate::EePlane::table_z`] (the
//! daemon configures both). Obstacles are vertical cylinders standing on the table.
//! The marker is a horizontal disc [`Marker::offset`] above the flange (paper §3.3:
//! a coloured circle on paper above the gripper, found by its hue). The gripper
//! ([`Tool`]) hangs below the flange as a vertical cylinder;
//! [`Scene::tool_clearance`] is its 3-D distance to the obstacles.
//!
//! [`SceneConfig`] is what a configuration file holds (`[scene]` in the daemon's
//! TOML); [`Scene`] is the runtime scene, with room for [`MAX_OBSTACLES`] obstacles
//! and no heap allocation after [`Scene::new`].

// `!(a <= b)` is used on purpose throughout: it is true for NaN, so one test
// refuses out-of-range and non-finite values alike.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use std::fmt;

/// Most obstacles a scene holds.
pub const MAX_OBSTACLES: usize = 32;

/// Largest `|x|` or `|y|` of an obstacle's centre, metres.
pub const MAX_OBSTACLE_COORD: f64 = 10.0;
/// Largest obstacle radius, metres.
pub const MAX_OBSTACLE_RADIUS: f64 = 1.0;
/// Largest obstacle height above the table, metres.
pub const MAX_OBSTACLE_HEIGHT: f64 = 2.0;
/// Largest `|value|` of any table or workspace coordinate and of `table_z`, metres.
pub const MAX_SCENE_COORD: f64 = 10.0;
/// Smallest area of the workspace quadrilateral, m² (1 cm × 1 cm).
pub const MIN_WORKSPACE_AREA: f64 = 1e-4;

/// A vertical cylinder standing on the table: centre (`x`, `y`) on the table top,
/// `radius` and `height` above the table, metres.
///
/// In a configuration file `id` is optional: 0 (the default) lets the scene assign
/// one.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Obstacle {
    /// Identifier, unique within a scene; 0 = not yet assigned.
    #[serde(default)]
    pub id: u64,
    /// Centre x on the table, metres.
    pub x: f64,
    /// Centre y on the table, metres.
    pub y: f64,
    /// Radius, metres, in (0, [`MAX_OBSTACLE_RADIUS`]].
    pub radius: f64,
    /// Height above the table top, metres, in (0, [`MAX_OBSTACLE_HEIGHT`]].
    pub height: f64,
}

impl Obstacle {
    /// An obstacle without an id yet (id 0).
    pub const fn new(x: f64, y: f64, radius: f64, height: f64) -> Self {
        Self {
            id: 0,
            x,
            y,
            radius,
            height,
        }
    }

    /// Checks that every value is finite, `|x|, |y| <=` [`MAX_OBSTACLE_COORD`],
    /// `radius` in (0, [`MAX_OBSTACLE_RADIUS`]] and `height` in
    /// (0, [`MAX_OBSTACLE_HEIGHT`]]. `index` only goes into the error (the
    /// obstacle's place in a list, or the slot it would take in a scene).
    pub fn validate(&self, index: usize) -> Result<(), SceneError> {
        let bad = |field, value, allowed| SceneError::BadObstacle {
            index,
            id: self.id,
            field,
            value,
            allowed,
        };
        for (field, value) in [("x", self.x), ("y", self.y)] {
            if !(value.abs() <= MAX_OBSTACLE_COORD) {
                return Err(bad(field, value, "[-10, 10] m"));
            }
        }
        if !(self.radius > 0.0 && self.radius <= MAX_OBSTACLE_RADIUS) {
            return Err(bad("radius", self.radius, "(0, 1] m"));
        }
        if !(self.height > 0.0 && self.height <= MAX_OBSTACLE_HEIGHT) {
            return Err(bad("height", self.height, "(0, 2] m"));
        }
        Ok(())
    }

    /// True when table-plane point (`x`, `y`) is inside the obstacle's footprint
    /// (its circle, boundary included).
    pub fn footprint_contains(&self, x: f64, y: f64) -> bool {
        let (dx, dy) = (x - self.x, y - self.y);
        dx * dx + dy * dy <= self.radius * self.radius
    }
}

/// The part of the table the arm works over: a convex quadrilateral of four
/// table-plane corners (x, y), metres, in order around it (either direction).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Workspace {
    /// The corners in order around the quadrilateral, (x, y) metres.
    pub corners: [[f64; 2]; 4],
}

impl Default for Workspace {
    /// The rectangle x ∈ [0.45, 0.80], y ∈ [−0.35, 0.35] that the RX90 reaches at
    /// the default plane (see [`crate::EePlane`]), counter-clockwise from
    /// (0.45, −0.35).
    fn default() -> Self {
        Self {
            corners: [[0.45, -0.35], [0.80, -0.35], [0.80, 0.35], [0.45, 0.35]],
        }
    }
}

impl Workspace {
    /// Checks that the corners are finite (`|value| <=` [`MAX_SCENE_COORD`]) and
    /// form a convex quadrilateral of area at least [`MIN_WORKSPACE_AREA`] whose
    /// corners all turn the same way (no three in a line, no bow tie).
    pub fn validate(&self) -> Result<(), SceneError> {
        for (corner, c) in self.corners.iter().enumerate() {
            for value in c {
                if !(value.abs() <= MAX_SCENE_COORD) {
                    return Err(SceneError::BadCorner {
                        corner,
                        x: c[0],
                        y: c[1],
                    });
                }
            }
        }
        let area = self.signed_area();
        if !(area.abs() >= MIN_WORKSPACE_AREA) {
            return Err(SceneError::DegenerateWorkspace { area: area.abs() });
        }
        for corner in 0..4 {
            // The turn at `corner`, scaled by the lengths of its two edges; it
            // must have the sign of the area and not be (nearly) straight.
            let turn = self.turn(corner);
            let c = self.corners;
            let (p, q, r) = (c[(corner + 3) % 4], c[corner], c[(corner + 1) % 4]);
            let scale = (q[0] - p[0]).hypot(q[1] - p[1]) * (r[0] - q[0]).hypot(r[1] - q[1]);
            if !(turn * area.signum() > 1e-9 * scale) {
                return Err(SceneError::NotConvex { corner });
            }
        }
        Ok(())
    }

    /// Signed area, m²: positive when the corners run counter-clockwise (seen
    /// from above).
    pub fn signed_area(&self) -> f64 {
        let c = &self.corners;
        let mut twice = 0.0;
        for i in 0..4 {
            let (p, q) = (c[i], c[(i + 1) % 4]);
            twice += p[0] * q[1] - q[0] * p[1];
        }
        0.5 * twice
    }

    /// Mean of the four corners, (x, y) metres.
    pub fn centre(&self) -> [f64; 2] {
        let c = &self.corners;
        [
            0.25 * (c[0][0] + c[1][0] + c[2][0] + c[3][0]),
            0.25 * (c[0][1] + c[1][1] + c[2][1] + c[3][1]),
        ]
    }

    /// True when table-plane point (`x`, `y`) is inside the (valid, convex)
    /// quadrilateral, boundary included.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        let sign = self.signed_area().signum();
        let c = &self.corners;
        (0..4).all(|i| {
            let (p, q) = (c[i], c[(i + 1) % 4]);
            let cross = (q[0] - p[0]) * (y - p[1]) - (q[1] - p[1]) * (x - p[0]);
            cross * sign >= 0.0
        })
    }

    /// Cross product of the edges into and out of `corner`.
    fn turn(&self, corner: usize) -> f64 {
        let c = &self.corners;
        let (p, q, r) = (c[(corner + 3) % 4], c[corner], c[(corner + 1) % 4]);
        (q[0] - p[0]) * (r[1] - q[1]) - (q[1] - p[1]) * (r[0] - q[0])
    }
}

/// The coloured disc above the gripper that the camera tracks: horizontal, of
/// `radius`, centred `offset` straight above the flange, coloured `rgb`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Marker {
    /// Disc radius, metres, in (0, 0.5].
    pub radius: f64,
    /// Height of the disc above the flange, metres, in [0, 1].
    pub offset: f64,
    /// Colour, 8-bit sRGB. Must be saturated (HSV saturation ≥ 0.5, value ≥ 0.25)
    /// so that a hue threshold finds it.
    pub rgb: [u8; 3],
}

impl Default for Marker {
    /// A 3 cm radius disc 5 cm above the flange, saturated green (0, 200, 0):
    /// hue 120°, saturation 1.
    fn default() -> Self {
        Self {
            radius: 0.03,
            offset: 0.05,
            rgb: [0, 200, 0],
        }
    }
}

impl Marker {
    /// Checks radius in (0, 0.5] m, offset in [0, 1] m and that the colour is
    /// saturated (see [`Marker::rgb`]).
    pub fn validate(&self) -> Result<(), SceneError> {
        if !(self.radius > 0.0 && self.radius <= 0.5) {
            return Err(SceneError::BadValue {
                field: "marker.radius",
                value: self.radius,
                allowed: "(0, 0.5] m",
            });
        }
        if !(self.offset >= 0.0 && self.offset <= 1.0) {
            return Err(SceneError::BadValue {
                field: "marker.offset",
                value: self.offset,
                allowed: "[0, 1] m",
            });
        }
        let max = self.rgb.iter().copied().max().unwrap_or(0);
        let min = self.rgb.iter().copied().min().unwrap_or(0);
        if max < 64 || 2 * u16::from(max - min) < u16::from(max) {
            return Err(SceneError::DullMarker { rgb: self.rgb });
        }
        Ok(())
    }
}

/// The gripper: a vertical cylinder of `radius` hanging `length` below the
/// flange (the tool points straight down in the working plane, see
/// [`crate::EePlane`]), metres. Only its clearance to the obstacles uses it
/// ([`Scene::tool_clearance`]); the camera does not draw it.
///
/// # Defaults
/// 0.16 m long, 0.03 m in radius: a small parallel gripper with its fingers.
/// At the default flange plane (0.25 m above the table) its lower end is
/// 0.09 m above the table, 0.03 m below the top of a 0.12 m obstacle (the
/// height the transfer learner's robots place), so such an obstacle is in the
/// tool's way and must be passed at a horizontal distance; one lower than
/// 0.09 m passes under it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Tool {
    /// Length below the flange, metres, in [0, 1].
    pub length: f64,
    /// Radius, metres, in [0, 0.5].
    pub radius: f64,
}

impl Default for Tool {
    /// 0.16 m long, 0.03 m radius (see the "Defaults" section).
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl Tool {
    /// The default tool: 0.16 m long, 0.03 m radius.
    pub const DEFAULT: Tool = Tool {
        length: 0.16,
        radius: 0.03,
    };

    /// Checks `length` in [0, 1] m and `radius` in [0, 0.5] m (a tool of zero
    /// length and radius is the flange point).
    pub fn validate(&self) -> Result<(), SceneError> {
        if !(self.length >= 0.0 && self.length <= 1.0) {
            return Err(SceneError::BadValue {
                field: "tool.length",
                value: self.length,
                allowed: "[0, 1] m",
            });
        }
        if !(self.radius >= 0.0 && self.radius <= 0.5) {
            return Err(SceneError::BadValue {
                field: "tool.radius",
                value: self.radius,
                allowed: "[0, 0.5] m",
            });
        }
        Ok(())
    }
}

/// Everything a configuration file says about the scene (`[scene]` in the
/// daemon's TOML); every field is optional.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SceneConfig {
    /// Height of the table top in the base frame, metres (keep it equal to
    /// [`crate::EePlane::table_z`]).
    pub table_z: f64,
    /// The table top's extent along x, `[min, max]` metres.
    pub table_x: [f64; 2],
    /// The table top's extent along y, `[min, max]` metres.
    pub table_y: [f64; 2],
    /// The workspace on the table.
    pub workspace: Workspace,
    /// The marker above the gripper.
    pub marker: Marker,
    /// The gripper below the flange (`[scene.tool]`; optional, default
    /// [`Tool::DEFAULT`]).
    pub tool: Tool,
    /// Obstacles on the table at start, at most [`MAX_OBSTACLES`].
    pub obstacles: Vec<Obstacle>,
}

impl Default for SceneConfig {
    /// Table at z = 0 spanning x ∈ [0.2, 1.1], y ∈ [−0.6, 0.6], the default
    /// workspace, marker and tool, no obstacles.
    fn default() -> Self {
        Self {
            table_z: 0.0,
            table_x: [0.2, 1.1],
            table_y: [-0.6, 0.6],
            workspace: Workspace::default(),
            marker: Marker::default(),
            tool: Tool::default(),
            obstacles: Vec::new(),
        }
    }
}

impl SceneConfig {
    /// Checks every value: `table_z` and the table extents finite within
    /// [`MAX_SCENE_COORD`], each extent `min < max`, the workspace valid and on the
    /// table, the marker and the tool valid, each obstacle valid, at most
    /// [`MAX_OBSTACLES`] of them, non-zero ids unique and below `u64::MAX`.
    pub fn validate(&self) -> Result<(), SceneError> {
        if !(self.table_z.abs() <= MAX_SCENE_COORD) {
            return Err(SceneError::BadValue {
                field: "table_z",
                value: self.table_z,
                allowed: "[-10, 10] m",
            });
        }
        for (field, [lo, hi]) in [("table_x", self.table_x), ("table_y", self.table_y)] {
            for value in [lo, hi] {
                if !(value.abs() <= MAX_SCENE_COORD) {
                    return Err(SceneError::BadValue {
                        field,
                        value,
                        allowed: "[-10, 10] m",
                    });
                }
            }
            if !(lo < hi) {
                return Err(SceneError::EmptyTable {
                    field,
                    min: lo,
                    max: hi,
                });
            }
        }
        self.workspace.validate()?;
        for (corner, c) in self.workspace.corners.iter().enumerate() {
            let on = |v: f64, [lo, hi]: [f64; 2]| lo <= v && v <= hi;
            if !(on(c[0], self.table_x) && on(c[1], self.table_y)) {
                return Err(SceneError::WorkspaceOffTable {
                    corner,
                    x: c[0],
                    y: c[1],
                });
            }
        }
        self.marker.validate()?;
        self.tool.validate()?;
        if self.obstacles.len() > MAX_OBSTACLES {
            return Err(SceneError::TooManyObstacles {
                count: self.obstacles.len(),
                max: MAX_OBSTACLES,
            });
        }
        for (index, o) in self.obstacles.iter().enumerate() {
            o.validate(index)?;
            if o.id == u64::MAX {
                return Err(SceneError::BadId { id: o.id });
            }
            if o.id != 0 && self.obstacles[..index].iter().any(|p| p.id == o.id) {
                return Err(SceneError::DuplicateId { id: o.id });
            }
        }
        Ok(())
    }
}

/// A scene value that cannot describe a working scene, or an obstacle request the
/// scene cannot grant.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// A scene value is not finite or out of its range.
    #[error("scene {field} = {value} is not in {allowed}")]
    BadValue {
        /// Which value.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// A table extent is empty.
    #[error("scene {field} = [{min}, {max}] is empty: min must be below max")]
    EmptyTable {
        /// `table_x` or `table_y`.
        field: &'static str,
        /// Lower end, metres.
        min: f64,
        /// Upper end, metres.
        max: f64,
    },
    /// A value of an obstacle is not finite or out of its range.
    #[error("obstacle #{index} (id {id}): {field} = {value} is not in {allowed}")]
    BadObstacle {
        /// Place of the obstacle in its list (or the slot it would take).
        index: usize,
        /// Its id (0 when not yet assigned).
        id: u64,
        /// Which value.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// A workspace corner is not finite or beyond [`MAX_SCENE_COORD`].
    #[error("workspace corner {corner} = ({x}, {y}) is not a finite point within 10 m")]
    BadCorner {
        /// Corner index, 0-based.
        corner: usize,
        /// Its x, metres.
        x: f64,
        /// Its y, metres.
        y: f64,
    },
    /// The workspace quadrilateral has (almost) no area.
    #[error("workspace is degenerate: area {area} m² is below 1e-4 m²")]
    DegenerateWorkspace {
        /// Its area, m².
        area: f64,
    },
    /// The workspace quadrilateral is not convex (or three corners are in a line).
    #[error("workspace is not convex at corner {corner}")]
    NotConvex {
        /// Corner index, 0-based.
        corner: usize,
    },
    /// A workspace corner is off the table top.
    #[error("workspace corner {corner} = ({x}, {y}) is off the table")]
    WorkspaceOffTable {
        /// Corner index, 0-based.
        corner: usize,
        /// Its x, metres.
        x: f64,
        /// Its y, metres.
        y: f64,
    },
    /// The marker colour is too dull for a hue threshold.
    #[error(
        "marker rgb {rgb:?} is not saturated enough for a hue threshold \
         (need saturation >= 0.5 and max channel >= 64)"
    )]
    DullMarker {
        /// The colour.
        rgb: [u8; 3],
    },
    /// More obstacles than a scene holds.
    #[error("{count} obstacles, at most {max} fit in a scene")]
    TooManyObstacles {
        /// How many there would be.
        count: usize,
        /// [`MAX_OBSTACLES`].
        max: usize,
    },
    /// Two obstacles share an id.
    #[error("obstacle id {id} is given twice")]
    DuplicateId {
        /// The id.
        id: u64,
    },
    /// An obstacle id that cannot be used (`u64::MAX`).
    #[error("obstacle id {id} is reserved")]
    BadId {
        /// The id.
        id: u64,
    },
    /// No obstacle has this id.
    #[error("no obstacle has id {id}")]
    UnknownObstacle {
        /// The id.
        id: u64,
    },
    /// Every id up to `u64::MAX` has been handed out.
    #[error("obstacle ids are exhausted")]
    IdsExhausted,
}

/// The runtime scene: table, workspace, marker and up to [`MAX_OBSTACLES`]
/// obstacles, held in a fixed array (no heap, so adding and removing obstacles
/// never allocates).
///
/// Every change bumps [`Scene::revision`]. Obstacle ids are assigned increasing
/// from 1 (or from one above the largest id given in the configuration) and never
/// reused.
///
/// Two scenes are equal when their table, workspace, marker, tool, obstacles
/// (with ids), next id and revision are.
#[derive(Clone)]
pub struct Scene {
    table_z: f64,
    table_x: [f64; 2],
    table_y: [f64; 2],
    workspace: Workspace,
    marker: Marker,
    tool: Tool,
    obstacles: [Obstacle; MAX_OBSTACLES],
    len: usize,
    next_id: u64,
    revision: u64,
}

impl fmt::Debug for Scene {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Scene")
            .field("table_z", &self.table_z)
            .field("table_x", &self.table_x)
            .field("table_y", &self.table_y)
            .field("workspace", &self.workspace)
            .field("marker", &self.marker)
            .field("tool", &self.tool)
            .field("obstacles", &self.obstacles())
            .field("next_id", &self.next_id)
            .field("revision", &self.revision)
            .finish()
    }
}

impl PartialEq for Scene {
    fn eq(&self, other: &Self) -> bool {
        self.same_static(other)
            && self.marker == other.marker
            && self.tool == other.tool
            && self.next_id == other.next_id
            && self.revision == other.revision
    }
}

impl Default for Scene {
    /// The scene of [`SceneConfig::default`].
    fn default() -> Self {
        Self::empty(&SceneConfig::default())
    }
}

impl Scene {
    /// The scene of a validated `config`: its obstacles in order, those with id 0
    /// given fresh ids above every id in the configuration. Revision 0.
    pub fn new(config: &SceneConfig) -> Result<Self, SceneError> {
        config.validate()?;
        let mut scene = Self::empty(config);
        scene.next_id = config
            .obstacles
            .iter()
            .map(|o| o.id)
            .max()
            .unwrap_or(0)
            .saturating_add(1);
        for o in &config.obstacles {
            let mut o = *o;
            if o.id == 0 {
                o.id = scene.take_id()?;
            }
            scene.obstacles[scene.len] = o;
            scene.len += 1;
        }
        Ok(scene)
    }

    fn empty(config: &SceneConfig) -> Self {
        Self {
            table_z: config.table_z,
            table_x: config.table_x,
            table_y: config.table_y,
            workspace: config.workspace,
            marker: config.marker,
            tool: config.tool,
            obstacles: [Obstacle::new(0.0, 0.0, 0.0, 0.0); MAX_OBSTACLES],
            len: 0,
            next_id: 1,
            revision: 0,
        }
    }

    fn take_id(&mut self) -> Result<u64, SceneError> {
        let id = self.next_id;
        self.next_id = id.checked_add(1).ok_or(SceneError::IdsExhausted)?;
        Ok(id)
    }

    /// Adds a cylinder at (`x`, `y`) of `radius` and `height`, metres, and returns
    /// its new id. Fails without changing anything when a value is out of range
    /// (see [`Obstacle::validate`]) or the scene is full.
    pub fn add(&mut self, x: f64, y: f64, radius: f64, height: f64) -> Result<u64, SceneError> {
        let mut o = Obstacle::new(x, y, radius, height);
        o.validate(self.len)?;
        if self.len == MAX_OBSTACLES {
            return Err(SceneError::TooManyObstacles {
                count: MAX_OBSTACLES + 1,
                max: MAX_OBSTACLES,
            });
        }
        o.id = self.take_id()?;
        self.obstacles[self.len] = o;
        self.len += 1;
        self.revision += 1;
        Ok(o.id)
    }

    /// Removes the obstacle with `id`; the others keep their order.
    pub fn remove(&mut self, id: u64) -> Result<(), SceneError> {
        let index = self
            .obstacles()
            .iter()
            .position(|o| o.id == id)
            .ok_or(SceneError::UnknownObstacle { id })?;
        self.obstacles.copy_within(index + 1..self.len, index);
        self.len -= 1;
        self.revision += 1;
        Ok(())
    }

    /// Removes every obstacle (ids are still not reused). Bumps the revision even
    /// when there were none.
    pub fn clear(&mut self) {
        self.len = 0;
        self.revision += 1;
    }

    /// Replaces the marker after [`Marker::validate`].
    pub fn set_marker(&mut self, marker: Marker) -> Result<(), SceneError> {
        marker.validate()?;
        self.marker = marker;
        self.revision += 1;
        Ok(())
    }

    /// Replaces the tool after [`Tool::validate`].
    pub fn set_tool(&mut self, tool: Tool) -> Result<(), SceneError> {
        tool.validate()?;
        self.tool = tool;
        self.revision += 1;
        Ok(())
    }

    /// The tool below the flange.
    pub fn tool(&self) -> &Tool {
        &self.tool
    }

    /// Smallest 3-D distance, metres, between the tool ([`Tool`]: a vertical
    /// cylinder hanging from `flange`, base frame, metres) and any obstacle
    /// cylinder; `None` when the scene has no obstacle.
    ///
    /// Both are vertical cylinders, so with `g` the horizontal gap between
    /// their sides (distance of the axes less both radii) and `h` the vertical
    /// gap between their height ranges (tool `[z − length, z]`, obstacle
    /// `[table_z, table_z + height]`; `h ≤ 0` when they overlap):
    /// - the height ranges overlap (`h ≤ 0`): the distance is `g`, negative
    ///   when they intersect (the horizontal penetration depth: how far the
    ///   tool must move sideways to come free);
    /// - the tool is above (or below) the obstacle (`h > 0`): `h` when their
    ///   footprints overlap (`g ≤ 0`), else `√(g² + h²)` (rim to rim).
    ///
    /// A non-finite `flange` gives `Some(NaN)` when there are obstacles.
    pub fn tool_clearance(&self, flange: [f64; 3]) -> Option<f64> {
        if self.len == 0 {
            return None;
        }
        if !flange.iter().all(|v| v.is_finite()) {
            return Some(f64::NAN);
        }
        let [x, y, z] = flange;
        let (tool_low, tool_high) = (z - self.tool.length, z);
        let mut best = f64::INFINITY;
        for o in self.obstacles() {
            let g = (x - o.x).hypot(y - o.y) - self.tool.radius - o.radius;
            let h = (self.table_z - tool_high).max(tool_low - (self.table_z + o.height));
            let d = if h <= 0.0 {
                g
            } else if g <= 0.0 {
                h
            } else {
                g.hypot(h)
            };
            best = best.min(d);
        }
        Some(best)
    }

    /// The obstacles, in the order they were added.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles[..self.len]
    }

    /// The obstacle with `id`, if any.
    pub fn obstacle(&self, id: u64) -> Option<&Obstacle> {
        self.obstacles().iter().find(|o| o.id == id)
    }

    /// Counts the changes since [`Scene::new`]: every successful add, remove,
    /// clear, marker and tool change adds one.
    pub fn revision(&self) -> u64 {
        self.revision
    }

    /// Height of the table top, metres.
    pub fn table_z(&self) -> f64 {
        self.table_z
    }

    /// The table top's extent along x, `[min, max]` metres.
    pub fn table_x(&self) -> [f64; 2] {
        self.table_x
    }

    /// The table top's extent along y, `[min, max]` metres.
    pub fn table_y(&self) -> [f64; 2] {
        self.table_y
    }

    /// True when table-plane point (`x`, `y`) is on the table top.
    pub fn table_contains(&self, x: f64, y: f64) -> bool {
        self.table_x[0] <= x && x <= self.table_x[1] && self.table_y[0] <= y && y <= self.table_y[1]
    }

    /// The workspace.
    pub fn workspace(&self) -> &Workspace {
        &self.workspace
    }

    /// The marker.
    pub fn marker(&self) -> &Marker {
        &self.marker
    }

    /// Centre of the marker disc when the flange is at `flange_position` (base
    /// frame, metres): [`Marker::offset`] straight above it.
    pub fn marker_centre(&self, flange_position: [f64; 3]) -> [f64; 3] {
        let [x, y, z] = flange_position;
        [x, y, z + self.marker.offset]
    }

    /// The configuration that rebuilds this scene (obstacles with their ids).
    pub fn to_config(&self) -> SceneConfig {
        SceneConfig {
            table_z: self.table_z,
            table_x: self.table_x,
            table_y: self.table_y,
            workspace: self.workspace,
            marker: self.marker,
            tool: self.tool,
            obstacles: self.obstacles().to_vec(),
        }
    }

    /// True when `other` has the same table, workspace and obstacles (what a
    /// rendered background depends on), whatever its marker and revision.
    pub(crate) fn same_static(&self, other: &Scene) -> bool {
        self.table_z == other.table_z
            && self.table_x == other.table_x
            && self.table_y == other.table_y
            && self.workspace == other.workspace
            && self.obstacles() == other.obstacles()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_config_is_valid() {
        let c = SceneConfig::default();
        c.validate().unwrap();
        let s = Scene::new(&c).unwrap();
        assert_eq!(s.revision(), 0);
        assert!(s.obstacles().is_empty());
        assert_eq!(s.workspace().centre(), [0.625, 0.0]);
        assert!((s.workspace().signed_area() - 0.35 * 0.7).abs() < 1e-12);
        assert!(s.workspace().contains(0.6, 0.3) && !s.workspace().contains(0.81, 0.0));
        assert!(s.table_contains(1.0, -0.5) && !s.table_contains(1.2, 0.0));
        assert_eq!(s, Scene::default());
    }

    #[test]
    fn add_remove_ids_and_revision() {
        let mut s = Scene::default();
        let a = s.add(0.6, 0.0, 0.05, 0.2).unwrap();
        let b = s.add(0.7, 0.1, 0.04, 0.3).unwrap();
        assert_eq!((a, b, s.revision()), (1, 2, 2));
        s.remove(a).unwrap();
        assert_eq!(s.revision(), 3);
        assert_eq!(s.remove(a), Err(SceneError::UnknownObstacle { id: a }));
        assert_eq!(s.revision(), 3);
        let c = s.add(0.5, 0.0, 0.05, 0.2).unwrap();
        assert_eq!(c, 3, "ids are never reused");
        let ids: Vec<u64> = s.obstacles().iter().map(|o| o.id).collect();
        assert_eq!(ids, [2, 3]);
        assert_eq!(s.obstacle(2).map(|o| o.x), Some(0.7));
        assert!(s.obstacle(1).is_none());
        // Equality looks at the obstacles there are, not at freed slots.
        let mut t = Scene::default();
        t.add(0.1, 0.0, 0.05, 0.2).unwrap();
        t.remove(1).unwrap();
        let mut u = Scene::default();
        u.add(0.2, 0.0, 0.05, 0.2).unwrap();
        u.remove(1).unwrap();
        assert_eq!(t, u);
        s.clear();
        assert!(s.obstacles().is_empty());
        assert_eq!(s.revision(), 5);
        assert_eq!(s.add(0.5, 0.0, 0.05, 0.2), Ok(4));
    }

    #[test]
    fn capacity_is_fixed() {
        let mut s = Scene::default();
        for k in 0..MAX_OBSTACLES {
            s.add(0.5 + 0.01 * k as f64, 0.0, 0.01, 0.1).unwrap();
        }
        let rev = s.revision();
        assert_eq!(
            s.add(0.5, 0.0, 0.01, 0.1),
            Err(SceneError::TooManyObstacles {
                count: MAX_OBSTACLES + 1,
                max: MAX_OBSTACLES
            })
        );
        assert_eq!((s.obstacles().len(), s.revision()), (MAX_OBSTACLES, rev));
        s.remove(5).unwrap();
        assert_eq!(s.add(0.5, 0.0, 0.01, 0.1), Ok(MAX_OBSTACLES as u64 + 1));
    }

    #[test]
    fn bad_obstacles_are_refused() {
        let mut s = Scene::default();
        let cases = [
            ((f64::NAN, 0.0, 0.1, 0.1), "x"),
            ((0.0, 10.5, 0.1, 0.1), "y"),
            ((0.0, 0.0, 0.0, 0.1), "radius"),
            ((0.0, 0.0, 1.5, 0.1), "radius"),
            ((0.0, 0.0, 0.1, f64::INFINITY), "height"),
            ((0.0, 0.0, 0.1, -1.0), "height"),
        ];
        for ((x, y, r, h), which) in cases {
            match s.add(x, y, r, h) {
                Err(SceneError::BadObstacle { field, .. }) => assert_eq!(field, which),
                other => panic!("{which}: {other:?}"),
            }
        }
        assert_eq!(s.revision(), 0);
        let e = s.add(0.0, 0.0, -0.2, 0.1).unwrap_err();
        assert_eq!(
            e.to_string(),
            "obstacle #0 (id 0): radius = -0.2 is not in (0, 1] m"
        );
    }

    #[test]
    fn config_ids_are_kept_and_zeros_assigned_above_them() {
        let mut c = SceneConfig {
            obstacles: vec![
                Obstacle::new(0.6, 0.0, 0.05, 0.2),
                Obstacle {
                    id: 7,
                    ..Obstacle::new(0.7, 0.0, 0.05, 0.2)
                },
                Obstacle::new(0.5, 0.2, 0.05, 0.2),
            ],
            ..SceneConfig::default()
        };
        let mut s = Scene::new(&c).unwrap();
        let ids: Vec<u64> = s.obstacles().iter().map(|o| o.id).collect();
        assert_eq!(ids, [8, 7, 9]);
        assert_eq!(s.add(0.6, 0.1, 0.02, 0.1), Ok(10));
        let back = Scene::new(&s.to_config()).unwrap();
        assert_eq!(back.obstacles(), s.obstacles());

        c.obstacles[0].id = 7;
        assert_eq!(Scene::new(&c), Err(SceneError::DuplicateId { id: 7 }));
        c.obstacles[0].id = u64::MAX;
        assert_eq!(Scene::new(&c), Err(SceneError::BadId { id: u64::MAX }));
        c.obstacles = vec![Obstacle::new(0.6, 0.0, 0.05, 0.2); MAX_OBSTACLES + 1];
        assert!(matches!(
            Scene::new(&c),
            Err(SceneError::TooManyObstacles { count: 33, .. })
        ));
        c.obstacles = vec![Obstacle::new(0.6, 0.0, 0.05, 0.0)];
        assert!(matches!(
            Scene::new(&c),
            Err(SceneError::BadObstacle {
                index: 0,
                field: "height",
                ..
            })
        ));
    }

    #[test]
    fn workspace_validation() {
        Workspace::default().validate().unwrap();
        let mut clockwise = Workspace::default();
        clockwise.corners.reverse();
        clockwise.validate().unwrap();
        assert!(clockwise.contains(0.6, 0.0) && !clockwise.contains(0.4, 0.0));
        let bow_tie = Workspace {
            corners: [[0.45, -0.35], [0.80, 0.35], [0.80, -0.35], [0.45, 0.35]],
        };
        assert!(matches!(
            bow_tie.validate(),
            Err(SceneError::NotConvex { .. }) | Err(SceneError::DegenerateWorkspace { .. })
        ));
        let dart = Workspace {
            corners: [[0.45, -0.35], [0.80, -0.35], [0.55, 0.0], [0.45, 0.35]],
        };
        assert_eq!(dart.validate(), Err(SceneError::NotConvex { corner: 2 }));
        let flat = Workspace {
            corners: [[0.45, 0.0], [0.6, 0.0], [0.7, 0.0], [0.8, 1e-6]],
        };
        assert!(matches!(
            flat.validate(),
            Err(SceneError::DegenerateWorkspace { .. })
        ));
        let three_in_line = Workspace {
            corners: [[0.45, -0.35], [0.60, -0.35], [0.80, -0.35], [0.45, 0.35]],
        };
        assert_eq!(
            three_in_line.validate(),
            Err(SceneError::NotConvex { corner: 1 })
        );
        let nan = Workspace {
            corners: [[0.45, -0.35], [f64::NAN, -0.35], [0.80, 0.35], [0.45, 0.35]],
        };
        assert!(matches!(
            nan.validate(),
            Err(SceneError::BadCorner { corner: 1, .. })
        ));
    }

    #[test]
    fn config_validation_names_the_offending_value() {
        let c = SceneConfig {
            table_z: f64::NAN,
            ..SceneConfig::default()
        };
        assert!(matches!(
            c.validate(),
            Err(SceneError::BadValue {
                field: "table_z",
                ..
            })
        ));
        let c = SceneConfig {
            table_y: [0.6, -0.6],
            ..SceneConfig::default()
        };
        assert!(matches!(
            c.validate(),
            Err(SceneError::EmptyTable {
                field: "table_y",
                ..
            })
        ));
        let c = SceneConfig {
            table_x: [0.5, 1.1],
            ..SceneConfig::default()
        };
        assert_eq!(
            c.validate(),
            Err(SceneError::WorkspaceOffTable {
                corner: 0,
                x: 0.45,
                y: -0.35
            })
        );
        let mut c = SceneConfig::default();
        c.marker.radius = 0.0;
        assert!(matches!(
            c.validate(),
            Err(SceneError::BadValue {
                field: "marker.radius",
                ..
            })
        ));
        let mut c = SceneConfig::default();
        c.marker.offset = -0.01;
        assert!(
            c.validate()
                .unwrap_err()
                .to_string()
                .contains("marker.offset")
        );
        let mut c = SceneConfig::default();
        c.marker.rgb = [120, 130, 120];
        assert_eq!(
            c.validate(),
            Err(SceneError::DullMarker {
                rgb: [120, 130, 120]
            })
        );
        c.marker.rgb = [200, 40, 0];
        c.validate().unwrap();
        let mut s = Scene::default();
        assert!(
            s.set_marker(Marker {
                radius: 2.0,
                ..Marker::default()
            })
            .is_err()
        );
        assert_eq!(s.revision(), 0);
        s.set_marker(Marker {
            radius: 0.02,
            ..Marker::default()
        })
        .unwrap();
        assert_eq!((s.marker().radius, s.revision()), (0.02, 1));
    }

    #[test]
    fn marker_centre_is_above_the_flange() {
        let s = Scene::default();
        assert_eq!(s.marker_centre([0.6, 0.1, 0.25]), [0.6, 0.1, 0.30]);
    }

    #[test]
    fn serde_partial_input_and_round_trip() {
        let c: SceneConfig = serde_json::from_str(
            r#"{"table_z": 0.0, "obstacles": [{"x": 0.6, "y": 0.0, "radius": 0.05, "height": 0.2},
                {"id": 4, "x": 0.7, "y": 0.1, "radius": 0.05, "height": 0.2}],
                "marker": {"radius": 0.025}}"#,
        )
        .unwrap();
        assert_eq!(c.obstacles[0].id, 0);
        assert_eq!(c.obstacles[1].id, 4);
        assert_eq!(c.marker.radius, 0.025);
        assert_eq!(c.marker.offset, 0.05);
        assert_eq!(c.workspace, Workspace::default());
        let back: SceneConfig = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
        assert_eq!(back, c);
        assert!(serde_json::from_str::<SceneConfig>(r#"{"tablez": 0.0}"#).is_err());
        assert!(
            serde_json::from_str::<SceneConfig>(r#"{"obstacles": [{"x": 0.6, "y": 0.0}]}"#)
                .is_err(),
            "radius and height are required"
        );
    }

    #[test]
    fn same_static_ignores_marker_and_revision() {
        let mut a = Scene::default();
        let b = a.clone();
        a.set_marker(Marker {
            radius: 0.02,
            ..Marker::default()
        })
        .unwrap();
        assert!(a.same_static(&b));
        let id = a.add(0.6, 0.0, 0.05, 0.2).unwrap();
        assert!(!a.same_static(&b));
        a.remove(id).unwrap();
        assert!(a.same_static(&b));
    }

    /// A scene of `obstacles` (x, y, radius, height) with the default tool
    /// (0.16 m long, 0.03 m radius) and the table at z = 0.
    fn with_obstacles(obstacles: &[(f64, f64, f64, f64)]) -> Scene {
        let mut s = Scene::default();
        for &(x, y, r, h) in obstacles {
            s.add(x, y, r, h).unwrap();
        }
        s
    }

    #[test]
    fn tool_defaults_reach_below_a_default_obstacle_top() {
        let t = Tool::default();
        assert_eq!((t.length, t.radius), (0.16, 0.03));
        // Flange at the default plane 0.25 m: the lower end 0.09 m above the
        // table, below the top of a 0.12 m obstacle.
        let low = crate::EePlane::default().z() - t.length;
        assert!((low - 0.09).abs() < 1e-12 && low < 0.12);
        assert_eq!(SceneConfig::default().tool, t);
        assert_eq!(Scene::default().tool(), &t);
    }

    #[test]
    fn tool_clearance_side_by_side() {
        // Obstacle r = 0.05, h = 0.12 at (0.6, 0); flange at z = 0.25, 0.2 m
        // away along x: the height ranges [0.09, 0.25] and [0, 0.12] overlap,
        // so the distance is horizontal: 0.2 − 0.03 − 0.05 = 0.12.
        let s = with_obstacles(&[(0.6, 0.0, 0.05, 0.12)]);
        let d = s.tool_clearance([0.8, 0.0, 0.25]).unwrap();
        assert!((d - 0.12).abs() < 1e-12, "{d}");
        // Diagonal: axes 0.3·√2 apart.
        let d = s.tool_clearance([0.9, 0.3, 0.25]).unwrap();
        assert!((d - (0.18f64.sqrt() - 0.08)).abs() < 1e-12, "{d}");
        // Touching.
        let d = s.tool_clearance([0.68, 0.0, 0.25]).unwrap();
        assert!(d.abs() < 1e-12, "{d}");
    }

    #[test]
    fn tool_clearance_above() {
        // A low obstacle (h = 0.05): the tool's end at 0.09 is 0.04 above its top.
        let s = with_obstacles(&[(0.6, 0.0, 0.05, 0.05)]);
        // Straight above (footprints overlap): the vertical gap.
        let d = s.tool_clearance([0.6, 0.0, 0.25]).unwrap();
        assert!((d - 0.04).abs() < 1e-12, "{d}");
        // Footprints overlap partly: still the vertical gap.
        let d = s.tool_clearance([0.65, 0.0, 0.25]).unwrap();
        assert!((d - 0.04).abs() < 1e-12, "{d}");
        // Beside and above: rim to rim, horizontal gap 0.03, vertical 0.04.
        let d = s.tool_clearance([0.71, 0.0, 0.25]).unwrap();
        assert!((d - 0.05).abs() < 1e-12, "{d}");
        // Higher flange: 0.14 above.
        let d = s.tool_clearance([0.6, 0.0, 0.35]).unwrap();
        assert!((d - 0.14).abs() < 1e-12, "{d}");
    }

    #[test]
    fn tool_clearance_overlapping_is_the_horizontal_depth() {
        let s = with_obstacles(&[(0.6, 0.0, 0.05, 0.12)]);
        // Axes 0.05 apart: 0.05 − 0.08 = −0.03 (3 cm into the obstacle).
        let d = s.tool_clearance([0.65, 0.0, 0.25]).unwrap();
        assert!((d + 0.03).abs() < 1e-12, "{d}");
        // Coaxial: the whole of both radii.
        let d = s.tool_clearance([0.6, 0.0, 0.25]).unwrap();
        assert!((d + 0.08).abs() < 1e-12, "{d}");
        // Barely in the height range (end 0.119 < top 0.12): still horizontal.
        let d = s.tool_clearance([0.6, 0.0, 0.279]).unwrap();
        assert!((d + 0.08).abs() < 1e-12, "{d}");
    }

    #[test]
    fn tool_clearance_takes_the_nearest_obstacle_and_none_without() {
        let mut s = Scene::default();
        assert_eq!(s.tool_clearance([0.6, 0.0, 0.25]), None);
        s.add(0.6, 0.0, 0.05, 0.12).unwrap();
        s.add(0.6, 0.3, 0.02, 0.12).unwrap();
        // 0.1 from the second's axis: 0.1 − 0.05 = 0.05; 0.2 from the first's:
        // 0.2 − 0.08 = 0.12.
        let d = s.tool_clearance([0.6, 0.2, 0.25]).unwrap();
        assert!((d - 0.05).abs() < 1e-12, "{d}");
        assert!(s.tool_clearance([f64::NAN, 0.0, 0.25]).unwrap().is_nan());
        // A tool of zero size is the flange point.
        s.set_tool(Tool {
            length: 0.0,
            radius: 0.0,
        })
        .unwrap();
        let d = s.tool_clearance([0.6, 0.0, 0.25]).unwrap();
        assert!((d - 0.13).abs() < 1e-12, "{d}");
        s.clear();
        assert_eq!(s.tool_clearance([0.6, 0.0, 0.25]), None);
    }

    #[test]
    fn tool_validation_and_config_round_trip() {
        let mut s = Scene::default();
        let rev = s.revision();
        for bad in [
            Tool {
                length: -0.01,
                ..Tool::DEFAULT
            },
            Tool {
                radius: f64::NAN,
                ..Tool::DEFAULT
            },
            Tool {
                length: 1.5,
                ..Tool::DEFAULT
            },
        ] {
            assert!(matches!(
                s.set_tool(bad),
                Err(SceneError::BadValue { field, .. }) if field.starts_with("tool.")
            ));
            let c = SceneConfig {
                tool: bad,
                ..SceneConfig::default()
            };
            assert!(c.validate().is_err());
        }
        assert_eq!(s.revision(), rev);
        let tool = Tool {
            length: 0.2,
            radius: 0.04,
        };
        s.set_tool(tool).unwrap();
        assert_eq!(s.revision(), rev + 1);
        let back = Scene::new(&s.to_config()).unwrap();
        assert_eq!(back.tool(), &tool);
        // Configurations without a tool still load; a partial tool takes the
        // other default; unknown keys are refused.
        let c: SceneConfig = serde_json::from_str(r#"{"table_z": 0.0}"#).unwrap();
        assert_eq!(c.tool, Tool::DEFAULT);
        let c: SceneConfig = serde_json::from_str(r#"{"tool": {"length": 0.1}}"#).unwrap();
        assert_eq!((c.tool.length, c.tool.radius), (0.1, 0.03));
        assert!(serde_json::from_str::<SceneConfig>(r#"{"tool": {"lenght": 0.1}}"#).is_err());
    }
}
