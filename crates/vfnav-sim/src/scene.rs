//! Scenes: a floor plan plus what the plan does not show (furniture, materials), and their
//! `vfnav-scene/1` JSON form (see `docs/FORMATS.md`).

use std::path::Path;

use serde::{Deserialize, Serialize};
use vfnav_floorplan::{FloorPlan, Point};

use crate::error::{Result, SimError};

/// The format tag of scene files.
pub const SCENE_FORMAT: &str = "vfnav-scene/1";

/// An RGB colour.
pub type Rgb = [u8; 3];

/// What a piece of furniture is (for the look and the statistics; the shape is what counts).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FurnitureKind {
    /// A table in the middle of a room.
    Table,
    /// A bed against a wall.
    Bed,
    /// A tall shelf against a wall.
    Shelf,
    /// A sofa against a wall.
    Sofa,
    /// A low cabinet against a wall.
    Cabinet,
    /// A plant or a bin: a cylinder.
    Plant,
    /// A desk (office floors): against a wall in an office, free-standing in an open-plan room.
    Desk,
    /// A low bench against a corridor wall (office floors).
    Bench,
}

/// The footprint of a piece of furniture.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Shape {
    /// A box, rotated by `yaw_rad` about its centre.
    Box {
        /// Centre, metres.
        center: Point,
        /// Half the size along its own x and y, metres.
        half_extents: [f64; 2],
        /// Rotation, radians counter-clockwise.
        yaw_rad: f64,
    },
    /// An upright cylinder.
    Cylinder {
        /// Centre, metres.
        center: Point,
        /// Radius, metres.
        radius_m: f64,
    },
}

impl Shape {
    /// Whether point `p` lies inside the footprint, grown by `margin` metres.
    pub fn contains(&self, p: Point, margin: f64) -> bool {
        match *self {
            Shape::Box { center, half_extents, yaw_rad } => {
                let (s, c) = yaw_rad.sin_cos();
                let d = [p[0] - center[0], p[1] - center[1]];
                let lx = c * d[0] + s * d[1];
                let ly = -s * d[0] + c * d[1];
                lx.abs() <= half_extents[0] + margin && ly.abs() <= half_extents[1] + margin
            }
            Shape::Cylinder { center, radius_m } => vfnav_floorplan::dist(p, center) <= radius_m + margin,
        }
    }

    /// The outline as a closed polygon (boxes: 4 corners; cylinders: 12 vertices).
    pub fn outline(&self) -> Vec<Point> {
        match *self {
            Shape::Box { center, half_extents, yaw_rad } => {
                let (s, c) = yaw_rad.sin_cos();
                [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]
                    .iter()
                    .map(|k| {
                        let (x, y) = (k[0] * half_extents[0], k[1] * half_extents[1]);
                        [center[0] + c * x - s * y, center[1] + s * x + c * y]
                    })
                    .collect()
            }
            Shape::Cylinder { center, radius_m } => (0..12)
                .map(|k| {
                    let a = k as f64 * std::f64::consts::TAU / 12.0;
                    // Circumscribed polygon: never smaller than the circle.
                    let r = radius_m / (std::f64::consts::PI / 12.0).cos();
                    [center[0] + r * a.cos(), center[1] + r * a.sin()]
                })
                .collect(),
        }
    }

    /// The bounding box `(min, max)` of the outline.
    pub fn bounds(&self) -> (Point, Point) {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in self.outline() {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        (lo, hi)
    }

    /// The centre.
    pub fn center(&self) -> Point {
        match *self {
            Shape::Box { center, .. } | Shape::Cylinder { center, .. } => center,
        }
    }
}

/// A piece of furniture: an extruded footprint from the floor up to `height_m`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Furniture {
    /// What it is.
    pub kind: FurnitureKind,
    /// Its footprint.
    pub shape: Shape,
    /// Its height, metres (0.3–2.0).
    pub height_m: f64,
    /// Its colour.
    pub color: Rgb,
}

/// A procedural wall texture.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Texture {
    /// One colour.
    Plain,
    /// Vertical stripes every `period_m` along the wall.
    Stripes {
        /// Stripe period, metres.
        period_m: f64,
    },
    /// Horizontal panels: a darker band below `height_m`.
    Wainscot {
        /// Height of the band, metres.
        height_m: f64,
    },
    /// A checker of `period_m` squares.
    Tiles {
        /// Tile size, metres.
        period_m: f64,
    },
}

/// How the walls of one room look.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Look {
    /// Base wall colour.
    pub wall: Rgb,
    /// Texture over it.
    pub texture: Texture,
    /// Texture contrast in [0, 1].
    pub contrast: f64,
}

/// The materials of a scene. `rooms[i]` is the look of room `i` of the plan's
/// [`vfnav_floorplan::Building`] at the default 0.1 m analysis; walls facing no room use `other`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Materials {
    /// Per room.
    pub rooms: Vec<Look>,
    /// For wall faces that face no room (outside, pockets).
    pub other: Look,
    /// Floor colour.
    pub floor: Rgb,
    /// Ceiling colour.
    pub ceiling: Rgb,
    /// Door leaf colour (closed doors).
    pub door: Rgb,
    /// Window glass colour.
    pub window: Rgb,
}

/// A floor plan with furniture and materials: what the renderer and the robot live in.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// The plan.
    pub plan: FloorPlan,
    /// Furniture the plan does not show.
    pub furniture: Vec<Furniture>,
    /// Colours and textures.
    pub materials: Materials,
    /// The seed it was furnished from.
    pub seed: u64,
}

#[derive(Serialize, Deserialize)]
struct SceneDoc {
    format: String,
    seed: u64,
    plan: serde_json::Value,
    furniture: Vec<Furniture>,
    materials: Materials,
}

/// How far outside the plan's bounding box a piece of furniture may reach, m.
pub const FURNITURE_MARGIN_M: f64 = 1.0;

impl Scene {
    /// Writes the scene as `vfnav-scene/1` JSON (stable bytes).
    pub fn to_json(&self) -> String {
        let plan: serde_json::Value = serde_json::from_str(&self.plan.to_json()).unwrap_or_default();
        let doc = SceneDoc {
            format: SCENE_FORMAT.into(),
            seed: self.seed,
            plan,
            furniture: self.furniture.clone(),
            materials: self.materials.clone(),
        };
        let mut s = serde_json::to_string_pretty(&doc).unwrap_or_default();
        s.push('\n');
        s
    }

    /// Reads and checks a `vfnav-scene/1` document. Never panics.
    pub fn from_json(text: &str) -> Result<Self> {
        let mut de = serde_json::Deserializer::from_str(text);
        let doc: SceneDoc = serde_path_to_error_free(&mut de)?;
        if doc.format != SCENE_FORMAT {
            return Err(SimError::SceneFormat { found: doc.format, expected: SCENE_FORMAT });
        }
        let plan = FloorPlan::from_json(&doc.plan.to_string())?;
        let (plan_lo, plan_hi) = plan.bounds();
        for (i, f) in doc.furniture.iter().enumerate() {
            let ok_h = f.height_m.is_finite() && f.height_m > 0.0 && f.height_m <= 3.0;
            let ok_shape = match f.shape {
                Shape::Box { center, half_extents, yaw_rad } => {
                    center.iter().chain(half_extents.iter()).all(|v| v.is_finite())
                        && yaw_rad.is_finite()
                        && half_extents.iter().all(|&h| h > 0.0)
                }
                Shape::Cylinder { center, radius_m } => {
                    center.iter().all(|v| v.is_finite()) && radius_m.is_finite() && radius_m > 0.0
                }
            };
            if !ok_h || !ok_shape {
                return Err(SimError::InvalidScene {
                    field: format!("furniture[{i}]"),
                    reason: "has a non-finite or non-positive size or height".into(),
                });
            }
            // The same size limit as plans: a piece must lie within the plan's bounding box grown
            // by FURNITURE_MARGIN_M (a piece far outside the building is a mistake, and would
            // make pictures and spatial indices as large as it).
            let (lo, hi) = f.shape.bounds();
            let m = FURNITURE_MARGIN_M;
            if lo[0] < plan_lo[0] - m
                || lo[1] < plan_lo[1] - m
                || hi[0] > plan_hi[0] + m
                || hi[1] > plan_hi[1] + m
            {
                return Err(SimError::InvalidScene {
                    field: format!("furniture[{i}]"),
                    reason: format!(
                        "reaches from ({:.1}, {:.1}) to ({:.1}, {:.1}) m, outside the plan's extent ({:.1}, {:.1})–({:.1}, {:.1}) m grown by {m} m",
                        lo[0], lo[1], hi[0], hi[1], plan_lo[0], plan_lo[1], plan_hi[0], plan_hi[1]
                    ),
                });
            }
        }
        Ok(Self { plan, furniture: doc.furniture, materials: doc.materials, seed: doc.seed })
    }

    /// Reads a scene file.
    pub fn read(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|source| SimError::Io { path: path.to_path_buf(), source })?;
        Self::from_json(&text)
    }

    /// Writes a scene file.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        std::fs::write(path, self.to_json())
            .map_err(|source| SimError::Io { path: path.to_path_buf(), source })
    }
}

/// Draws the scene's furniture (filled outlines, darkened colours) over a plan canvas.
pub fn draw_furniture(canvas: &mut vfnav_floorplan::Canvas, scene: &Scene) {
    for f in &scene.furniture {
        let c = [f.color[0] / 2 + 40, f.color[1] / 2 + 40, f.color[2] / 2 + 40];
        let outline = f.shape.outline();
        canvas.polygon(&outline, c, 0.85);
        let mut closed = outline.clone();
        closed.push(outline[0]);
        canvas.polyline(&closed, 1.0, [40, 40, 40]);
    }
}

/// Deserializes with the failing path in the error.
fn serde_path_to_error_free<'de, T: Deserialize<'de>>(
    de: &mut serde_json::Deserializer<serde_json::de::StrRead<'de>>,
) -> Result<T> {
    serde_path_to_error::deserialize(de)
        .map_err(|e| SimError::SceneJson { path: e.path().to_string(), message: e.inner().to_string() })
}
