//! The 2.5D renderer: one ray per image column through walls, windows, door openings and
//! furniture, painted far to near; floor and ceiling shaded by distance.
//!
//! Panorama column `c` of `W` looks at bearing `2π·c/W` counter-clockwise from the heading
//! (column 0 straight ahead, `W/4` to the left). Rows follow [`Projection`]: by default a pinhole
//! vertical projection with a 90° field of view (row `v` of `H` sees elevation
//! `atan((H/2 − v − 0.5) / (H/2))`), or equirectangular rows as 360° cameras write them (row `v`
//! sees elevation `(H/2 − v − 0.5) · vfov / H`).
//!
//! [`Realism`] (optional) adds what real homes show and flat colours do not: floor patterns,
//! ceiling lights, over-exposed windows, sunlight patches and darkened corners.

use std::path::Path;

use rand::Rng;
use vfnav_floorplan::{Building, BuildingParams, Point, SegmentIndex, SlabKind, slabs};

pub use vfnav_core::Image;

use crate::error::{Result, SimError};
use crate::robot::Pose;
use crate::scene::{Look, Rgb, Scene, Texture};

/// How image rows map to elevation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Projection {
    /// A pinhole camera with a 90° vertical field of view (the navigator's cameras).
    #[default]
    Pinhole,
    /// Equirectangular rows: elevation linear in the row, `vfov_deg` from the top row's upper
    /// edge to the bottom row's lower edge (180° for a full 2:1 panorama).
    Equirect {
        /// Vertical field of view, degrees.
        vfov_deg: f64,
    },
}

impl Projection {
    /// The tangent of the elevation at the centre of row `v` of `h` (`half` = h/2 − 0.5, `f` the
    /// pinhole focal length in pixels).
    fn tan_of_row(self, v: f64, half: f64, f: f64, h: usize) -> f64 {
        match self {
            Projection::Pinhole => (half - v) / f,
            Projection::Equirect { vfov_deg } => ((half - v) * vfov_deg.to_radians() / h as f64).tan(),
        }
    }

    /// The (fractional) row that sees a point `dz` above the camera at horizontal `depth`.
    fn row_of(self, dz: f64, depth: f64, half: f64, f: f64, h: usize) -> f64 {
        match self {
            Projection::Pinhole => half - f * dz / depth,
            Projection::Equirect { vfov_deg } => {
                half - (dz / depth).atan() * h as f64 / vfov_deg.to_radians()
            }
        }
    }
}

/// Camera and building heights.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraParams {
    /// Camera height above the floor, metres.
    pub height_m: f64,
    /// Wall (and ceiling) height, metres.
    pub wall_height_m: f64,
    /// Top of door openings, metres.
    pub door_height_m: f64,
    /// Window sill and top, metres.
    pub window_m: [f64; 2],
    /// Nothing farther than this is drawn, metres.
    pub max_range_m: f64,
    /// How the panorama's rows map to elevation (the forward camera is always a pinhole).
    pub projection: Projection,
}

impl Default for CameraParams {
    fn default() -> Self {
        Self {
            height_m: 1.0,
            wall_height_m: 2.6,
            door_height_m: 2.1,
            window_m: [0.9, 2.1],
            max_range_m: 60.0,
            projection: Projection::Pinhole,
        }
    }
}

impl CameraParams {
    /// The default camera in a building of `plan`'s ceiling height, when the plan gives one
    /// (walls that high; doors and windows kept below it).
    pub fn for_plan(plan: &vfnav_floorplan::FloorPlan) -> Self {
        let d = Self::default();
        match plan.ceiling_m {
            Some(c) => Self {
                wall_height_m: c,
                door_height_m: d.door_height_m.min(c - 0.1),
                window_m: [d.window_m[0].min(c - 0.4), d.window_m[1].min(c - 0.1)],
                ..d
            },
            None => d,
        }
    }
}

/// Writes `img` as a PNG.
pub fn save_png(img: &Image, path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    let buf = image::RgbImage::from_raw(img.width as u32, img.height as u32, img.data.clone()).ok_or_else(
        || SimError::Image { path: path.to_path_buf(), message: "buffer size mismatch".into() },
    )?;
    buf.save_with_format(path, image::ImageFormat::Png)
        .map_err(|e| SimError::Image { path: path.to_path_buf(), message: e.to_string() })
}

/// Photometric jitter for training: brightness and per-channel gains.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Photometric {
    /// Gain per channel (brightness × colour).
    pub gain: [f32; 3],
}

impl Photometric {
    /// No change.
    pub const IDENTITY: Self = Self { gain: [1.0; 3] };

    /// A random jitter: brightness in [0.7, 1.3], colour gains in [0.9, 1.1].
    pub fn random(rng: &mut impl Rng) -> Self {
        let b: f32 = rng.random_range(0.7..1.3);
        Self {
            gain: [
                b * rng.random_range(0.9..1.1),
                b * rng.random_range(0.9..1.1),
                b * rng.random_range(0.9..1.1),
            ],
        }
    }

    /// Applies the jitter in place.
    pub fn apply(&self, img: &mut Image) {
        if *self == Self::IDENTITY {
            return;
        }
        let luts: [[u8; 256]; 3] = std::array::from_fn(|c| {
            std::array::from_fn(|v| (v as f32 * self.gain[c]).round().clamp(0.0, 255.0) as u8)
        });
        for px in img.data.chunks_exact_mut(3) {
            for c in 0..3 {
                px[c] = luts[c][px[c] as usize];
            }
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Surface {
    Wall,
    Window,
    Door,
    Lintel,
    Furniture,
}

#[derive(Clone, Copy, Debug)]
struct Seg {
    surface: Surface,
    opaque: bool,
    z: [f32; 2],
    look: Look,
    color: Rgb,
    origin: Point,
    dir: Point,
    normal: Point,
}

/// Renders panoramas and forward views of a scene. Immutable and `Sync`: share it across threads.
#[derive(Clone, Debug)]
pub struct Renderer {
    index: SegmentIndex,
    segs: Vec<Seg>,
    floor: Rgb,
    ceiling: Rgb,
    window: Rgb,
    door: Rgb,
    cam: CameraParams,
    realism: Option<Realism>,
}

/// The floor's pattern under [`Realism`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FloorPattern {
    /// Wooden planks along x, `plank_m` wide, boards 1.6 m long, each a little lighter or darker.
    Wood {
        /// Plank width, metres.
        plank_m: f64,
    },
    /// Square tiles of `period_m` with grout lines.
    Tiles {
        /// Tile size, metres.
        period_m: f64,
    },
    /// Carpet: fine noise.
    Carpet,
    /// Polished concrete: large soft blotches.
    Concrete,
}

/// Photo-like appearance (see the module docs): what the renderer adds over the scene's flat
/// materials. Made by [`crate::photo::realism`] from a seed.
#[derive(Clone, Debug, PartialEq)]
pub struct Realism {
    /// The floor's pattern.
    pub floor: FloorPattern,
    /// Pattern contrast in [0, 1].
    pub floor_contrast: f32,
    /// Ceiling lights: centre and radius, metres.
    pub lights: Vec<(Point, f64)>,
    /// Window brightness (over 1: over-exposed).
    pub window_gain: f32,
    /// Sunlit floor patches: centre and half extents (axis-aligned), metres.
    pub sun: Vec<(Point, [f64; 2])>,
    /// Darkening of walls near the floor and the ceiling (ambient occlusion), in [0, 1].
    pub corner_shade: f32,
    /// A skirting board of this height (metres) and colour along the foot of every wall;
    /// `None`: the scene's own (a darker band of 0.08 m in the wall's colour). A height of 0:
    /// none at all.
    pub skirting: Option<(f64, Rgb)>,
}

/// A hash of a lattice cell to [0, 1).
fn hash2(i: i64, j: i64, salt: u64) -> f32 {
    let mut h = (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (j as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ salt;
    h ^= h >> 31;
    h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h ^= h >> 29;
    (h >> 40) as f32 / (1u64 << 24) as f32
}

impl Realism {
    /// The floor's brightness factor at (x, y).
    fn floor_factor(&self, p: Point) -> f32 {
        let c = self.floor_contrast;
        let k = match self.floor {
            FloorPattern::Wood { plank_m } => {
                let row = (p[1] / plank_m).floor() as i64;
                let off = hash2(row, 0, 1) as f64 * 2.0;
                let board = ((p[0] + off) / 1.6).floor() as i64;
                let seam =
                    (p[1] / plank_m).rem_euclid(1.0) < 0.04 || ((p[0] + off) / 1.6).rem_euclid(1.0) < 0.01;
                let grain = ((p[0] * 9.0 + row as f64).sin() * 0.5 + 0.5) as f32 * 0.3;
                if seam { 1.0 - c } else { 1.0 - c * (0.5 * hash2(row, board, 2) + grain) }
            }
            FloorPattern::Tiles { period_m } => {
                let (u, v) = ((p[0] / period_m).rem_euclid(1.0), (p[1] / period_m).rem_euclid(1.0));
                let cell = hash2((p[0] / period_m).floor() as i64, (p[1] / period_m).floor() as i64, 3);
                if u < 0.03 || v < 0.03 { 1.0 - c } else { 1.0 - 0.3 * c * cell }
            }
            FloorPattern::Carpet => 1.0 - c * hash2((p[0] * 60.0) as i64, (p[1] * 60.0) as i64, 4),
            FloorPattern::Concrete => {
                1.0 - 0.5 * c * hash2((p[0] * 1.5).floor() as i64, (p[1] * 1.5).floor() as i64, 5)
            }
        };
        let sunny = self.sun.iter().any(|(q, h)| (p[0] - q[0]).abs() < h[0] && (p[1] - q[1]).abs() < h[1]);
        if sunny { k * 1.6 } else { k }
    }

    /// Whether a ceiling point is lit by a light.
    fn lit(&self, p: Point) -> bool {
        self.lights.iter().any(|(q, r)| vfnav_floorplan::dist(p, *q) < *r)
    }
}

/// `base` times `k`, saturating.
fn scaled(base: Rgb, k: f32) -> Rgb {
    [
        (base[0] as f32 * k).min(255.0) as u8,
        (base[1] as f32 * k).min(255.0) as u8,
        (base[2] as f32 * k).min(255.0) as u8,
    ]
}

fn unit(a: Point, b: Point) -> (Point, Point) {
    let d = vfnav_floorplan::sub(b, a);
    let l = d[0].hypot(d[1]).max(1e-12);
    let u = [d[0] / l, d[1] / l];
    (u, [-u[1], u[0]])
}

impl Renderer {
    /// Builds the renderer for `scene`.
    pub fn new(scene: &Scene, cam: CameraParams) -> Result<Self> {
        let building = Building::new(scene.plan.clone(), BuildingParams::default())?;
        Ok(Self::for_building(scene, &building, cam))
    }

    /// Builds the renderer for `scene`, whose plan's building (default parameters) is `building`.
    pub fn for_building(scene: &Scene, building: &Building, cam: CameraParams) -> Self {
        let mats = &scene.materials;
        let look_at = |p: Point| -> Look {
            building.room_near(p, 0.15).and_then(|r| mats.rooms.get(r).copied()).unwrap_or(mats.other)
        };
        let mut segments = Vec::new();
        let mut segs = Vec::new();
        let (hw, hd) = (cam.wall_height_m as f32, cam.door_height_m as f32);
        for slab in slabs(&scene.plan) {
            let open = slab.kind == SlabKind::Door && scene.plan.doors[slab.index].open;
            if open {
                let (dir, normal) = unit(slab.a, slab.b);
                let mid = vfnav_floorplan::midpoint(slab.a, slab.b);
                let look = look_at(vfnav_floorplan::add_scaled(mid, slab.half_thickness + 0.06, normal));
                segments.push((slab.a, slab.b));
                segs.push(Seg {
                    surface: Surface::Lintel,
                    opaque: false,
                    z: [hd, hw],
                    look,
                    color: look.wall,
                    origin: slab.a,
                    dir,
                    normal,
                });
                continue;
            }
            let surface = match slab.kind {
                SlabKind::Wall => Surface::Wall,
                SlabKind::Window => Surface::Window,
                SlabKind::Door => Surface::Door,
            };
            let c = slab.corners();
            let centre = vfnav_floorplan::midpoint(slab.a, slab.b);
            for e in 0..4 {
                let (a, b) = (c[e], c[(e + 1) % 4]);
                let (dir, mut normal) = unit(a, b);
                let mid = vfnav_floorplan::midpoint(a, b);
                if vfnav_floorplan::dot(normal, vfnav_floorplan::sub(mid, centre)) < 0.0 {
                    normal = [-normal[0], -normal[1]];
                }
                let look = look_at(vfnav_floorplan::add_scaled(mid, 0.06, normal));
                segments.push((a, b));
                segs.push(Seg {
                    surface,
                    opaque: true,
                    z: [0.0, hw],
                    look,
                    color: look.wall,
                    origin: a,
                    dir,
                    normal,
                });
            }
        }
        for f in &scene.furniture {
            let outline = f.shape.outline();
            let plain = Look { wall: f.color, texture: Texture::Plain, contrast: 0.0 };
            for e in 0..outline.len() {
                let (a, b) = (outline[e], outline[(e + 1) % outline.len()]);
                let (dir, normal) = unit(a, b);
                segments.push((a, b));
                segs.push(Seg {
                    surface: Surface::Furniture,
                    opaque: false,
                    z: [0.0, f.height_m as f32],
                    look: plain,
                    color: f.color,
                    origin: a,
                    dir,
                    normal,
                });
            }
        }
        Self {
            index: SegmentIndex::new(&segments, 0.5),
            segs,
            floor: mats.floor,
            ceiling: mats.ceiling,
            window: mats.window,
            door: mats.door,
            cam,
            realism: None,
        }
    }

    /// The same renderer with photo-like appearance.
    pub fn with_realism(mut self, realism: Realism) -> Self {
        self.realism = Some(realism);
        self
    }

    /// The camera parameters.
    pub fn camera(&self) -> &CameraParams {
        &self.cam
    }

    fn background(&self, h: usize, f: f64, proj: Projection) -> Vec<Rgb> {
        let ch = self.cam.height_m;
        let up = self.cam.wall_height_m - ch;
        (0..h)
            .map(|v| {
                let tan = match proj {
                    Projection::Pinhole => (h as f64 * 0.5 - v as f64 - 0.5) / f,
                    p => p.tan_of_row(v as f64, h as f64 * 0.5 - 0.5, f, h),
                };
                let (base, d) =
                    if tan < 0.0 { (self.floor, ch / -tan) } else { (self.ceiling, up / tan.max(1e-6)) };
                let s = 1.0 / (1.0 + 0.06 * d);
                let s = (0.35 + 0.65 * s) as f32;
                [(base[0] as f32 * s) as u8, (base[1] as f32 * s) as u8, (base[2] as f32 * s) as u8]
            })
            .collect()
    }

    /// Renders one column into `col` (`h` pixels, top first).
    #[allow(clippy::too_many_arguments)]
    fn column(
        &self,
        origin: Point,
        bearing: f64,
        depth_scale: f64,
        f: f64,
        h: usize,
        proj: Projection,
        bg: &[Rgb],
        hits: &mut Vec<(f64, u32)>,
        col: &mut [Rgb],
    ) {
        col.copy_from_slice(bg);
        let dir = [bearing.cos(), bearing.sin()];
        if let Some(real) = &self.realism {
            // Floor and ceiling points of this column: patterns, lights and sun.
            let (ch, up) = (self.cam.height_m, self.cam.wall_height_m - self.cam.height_m);
            let half = h as f64 * 0.5 - 0.5;
            for (v, px) in col.iter_mut().enumerate() {
                let tan = proj.tan_of_row(v as f64, half, f, h) / depth_scale;
                if tan < 0.0 {
                    let d = ch / -tan;
                    *px = scaled(*px, real.floor_factor([origin[0] + d * dir[0], origin[1] + d * dir[1]]));
                } else if tan > 1e-6 {
                    let d = up / tan;
                    if real.lit([origin[0] + d * dir[0], origin[1] + d * dir[1]]) {
                        *px = [255, 250, 235];
                    }
                }
            }
        }
        hits.clear();
        self.index.raycast(origin, dir, self.cam.max_range_m, |s, t| {
            hits.push((t, s as u32));
            self.segs[s].opaque
        });
        let nearest_opaque = hits
            .iter()
            .filter(|(_, s)| self.segs[*s as usize].opaque)
            .map(|h| h.0)
            .fold(f64::INFINITY, f64::min);
        hits.retain(|h| h.0 <= nearest_opaque);
        hits.sort_by(|a, b| b.0.total_cmp(&a.0));
        let ch = self.cam.height_m;
        let half = h as f64 * 0.5 - 0.5;
        for &(t, s) in hits.iter() {
            let seg = &self.segs[s as usize];
            let depth = (t * depth_scale).max(1e-3);
            let top = proj.row_of(seg.z[1] as f64 - ch, depth, half, f, h);
            let bottom = proj.row_of(seg.z[0] as f64 - ch, depth, half, f, h);
            let v0 = top.ceil().max(0.0) as usize;
            let v1 = bottom.floor().min(h as f64 - 1.0);
            if v1 < 0.0 || v0 as f64 > v1 {
                continue;
            }
            let v1 = v1 as usize;
            let p = [origin[0] + t * dir[0], origin[1] + t * dir[1]];
            let u = vfnav_floorplan::dot(vfnav_floorplan::sub(p, seg.origin), seg.dir);
            let cos_inc = vfnav_floorplan::dot(dir, seg.normal).abs();
            let shade = ((0.45 + 0.55 * cos_inc) / (1.0 + 0.06 * t)) as f32;
            let corner = self.realism.as_ref().map_or(0.0, |r| r.corner_shade);
            let skirting = self.realism.as_ref().and_then(|r| r.skirting);
            let glow = self.realism.as_ref().map_or(1.0, |r| r.window_gain);
            for v in v0..=v1 {
                let z = ch + proj.tan_of_row(v as f64, half, f, h) * depth;
                let (base, tex) = match seg.surface {
                    Surface::Window if z >= self.cam.window_m[0] && z < self.cam.window_m[1] => {
                        // Glass is lit from outside: under realism as bright as `glow`, whatever
                        // the distance and angle.
                        (self.window, if glow == 1.0 { 1.0 } else { glow / shade.max(1e-3) })
                    }
                    Surface::Door if z < self.cam.door_height_m => (self.door, 1.0),
                    Surface::Furniture => (seg.color, if (seg.z[1] as f64 - z) < 0.04 { 0.7 } else { 1.0 }),
                    _ => match skirting {
                        Some((height, color)) if z < height => (color, 1.0),
                        Some(_) => (seg.color, texture(&seg.look, u, z.max(0.08))),
                        None => (seg.color, texture(&seg.look, u, z)),
                    },
                };
                let mut k = shade * tex;
                if corner > 0.0 && seg.surface != Surface::Furniture {
                    let near = (z.min(self.cam.wall_height_m - z) / 0.3).clamp(0.0, 1.0) as f32;
                    k *= 1.0 - corner * (1.0 - near);
                }
                col[v] = [
                    (base[0] as f32 * k).min(255.0) as u8,
                    (base[1] as f32 * k).min(255.0) as u8,
                    (base[2] as f32 * k).min(255.0) as u8,
                ];
            }
        }
    }

    /// Renders a 360° panorama of `width × height` at `pose` into `out` (resized as needed).
    pub fn panorama(&self, pose: Pose, width: usize, height: usize, out: &mut Image) {
        self.render(pose, width, height, true, out);
    }

    /// Renders the forward camera (90° horizontal and vertical field of view) into `out`.
    pub fn forward(&self, pose: Pose, width: usize, height: usize, out: &mut Image) {
        self.render(pose, width, height, false, out);
    }

    fn render(&self, pose: Pose, width: usize, height: usize, panoramic: bool, out: &mut Image) {
        if out.width != width || out.height != height || out.data.len() != width * height * 3 {
            *out = Image::new(width, height);
        }
        if width == 0 || height == 0 {
            return;
        }
        let f = height as f64 * 0.5;
        let proj = if panoramic { self.cam.projection } else { Projection::Pinhole };
        let bg = self.background(height, f, proj);
        let mut hits = Vec::with_capacity(16);
        let mut col = vec![[0u8; 3]; height];
        let origin = [pose.x, pose.y];
        for c in 0..width {
            let (bearing, depth_scale) = if panoramic {
                (pose.yaw + std::f64::consts::TAU * c as f64 / width as f64, 1.0)
            } else {
                let half_w = width as f64 * 0.5;
                let off = ((half_w - c as f64 - 0.5) / half_w).atan();
                (pose.yaw + off, off.cos())
            };
            self.column(origin, bearing, depth_scale, f, height, proj, &bg, &mut hits, &mut col);
            for (v, px) in col.iter().enumerate() {
                let k = (v * width + c) * 3;
                out.data[k..k + 3].copy_from_slice(px);
            }
        }
    }
}

/// The texture factor of a wall look at (u along the wall, z height), metres.
fn texture(look: &Look, u: f64, z: f64) -> f32 {
    if z < 0.08 {
        return 0.55; // skirting board
    }
    let c = look.contrast as f32;
    match look.texture {
        Texture::Plain => 1.0,
        Texture::Stripes { period_m } => {
            if (u / period_m).floor() as i64 % 2 == 0 {
                1.0
            } else {
                1.0 - c
            }
        }
        Texture::Wainscot { height_m } => {
            if z < height_m {
                1.0 - c
            } else if z < height_m + 0.04 {
                1.0 - 2.0 * c
            } else {
                1.0
            }
        }
        Texture::Tiles { period_m } => {
            if ((u / period_m).floor() as i64 + (z / period_m).floor() as i64) % 2 == 0 {
                1.0
            } else {
                1.0 - c
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Materials;
    use vfnav_floorplan::{FloorPlan, Wall};

    fn plain_scene(w: f64, h: f64) -> Scene {
        let wall = |a: Point, b: Point| Wall { a, b, thickness: 0.1 };
        let look = Look { wall: [200, 100, 50], texture: Texture::Plain, contrast: 0.0 };
        Scene {
            plan: FloorPlan {
                name: "box".into(),
                walls: vec![
                    wall([0.0, 0.0], [w, 0.0]),
                    wall([w, 0.0], [w, h]),
                    wall([w, h], [0.0, h]),
                    wall([0.0, h], [0.0, 0.0]),
                ],
                doors: vec![],
                windows: vec![],
                rooms: vec![],
                ceiling_m: None,
            },
            furniture: vec![],
            materials: Materials {
                rooms: vec![look],
                other: look,
                floor: [80, 80, 80],
                ceiling: [240, 240, 240],
                door: [120, 70, 30],
                window: [170, 220, 250],
            },
            seed: 0,
        }
    }

    #[test]
    fn wall_height_in_pixels_matches_projection() {
        let scene = plain_scene(10.0, 10.0);
        let r = Renderer::new(&scene, CameraParams::default()).unwrap();
        let mut img = Image::new(0, 0);
        // Facing the east wall (face at x = 9.95) from x = 7.95: distance 2 m.
        let d = 2.0;
        let pose = Pose { x: 9.95 - d, y: 5.0, yaw: 0.0 };
        let h = 128;
        r.panorama(pose, 256, h, &mut img);
        let wall_rows =
            (0..h).filter(|&v| img.pixel(0, v)[0] as i32 > img.pixel(0, v)[2] as i32 + 40).count();
        // Rows whose centre sees z in [0, 2.6]: f = H/2, (2.6 - 1.0)/d and (1.0 - 0)/d above/below.
        let f = h as f64 / 2.0;
        let expected = f * (2.6 - 1.0) / d + f * 1.0 / d;
        assert!((wall_rows as f64 - expected).abs() <= 2.0, "{wall_rows} rows, expected {expected:.1}");
    }

    #[test]
    fn equirect_rows_put_the_floor_and_ceiling_boundaries_where_the_layout_says() {
        // Red walls, grey floor, white ceiling; a camera at 1.4 m under a 2.5 m ceiling.
        let scene = plain_scene(6.0, 4.0);
        let cam = CameraParams {
            height_m: 1.4,
            wall_height_m: 2.5,
            projection: Projection::Equirect { vfov_deg: 180.0 },
            ..CameraParams::default()
        };
        let r = Renderer::new(&scene, cam).unwrap();
        let (w, h) = (256, 128);
        let mut img = Image::new(w, h);
        let origin = [2.0, 1.5];
        r.panorama(Pose { x: origin[0], y: origin[1], yaw: 0.3 }, w, h, &mut img);
        let caster = vfnav_floorplan::RayCaster::new(&scene.plan);
        let lay = crate::photo::column_layout(&caster, origin, 0.3, w, 30.0, &mut Vec::new());
        let row = |e: f64| h as f64 * 0.5 - e.to_degrees() * h as f64 / 180.0;
        let red = |c: usize, v: usize| {
            let p = img.pixel(c, v);
            p[0] as i32 > p[2] as i32 + 40
        };
        for (c, l) in lay.iter().enumerate() {
            // The wall's rows in this column, bottom and top.
            let wall: Vec<usize> = (0..h).filter(|&v| red(c, v)).collect();
            let (top, bottom) = (wall[0] as f64, *wall.last().unwrap() as f64);
            let f = row(-(1.4 / l.floor_m).atan());
            let u = row(((2.5 - 1.4) / l.ceiling_m).atan());
            assert!((bottom - f).abs() <= 1.5, "column {c}: wall ends at row {bottom}, layout says {f:.1}");
            assert!((top - u).abs() <= 1.5, "column {c}: wall starts at row {top}, layout says {u:.1}");
        }
    }

    #[test]
    fn rotating_by_whole_columns_shifts_the_panorama() {
        let scene = crate::furnish::furnish(
            &crate::house::generate_house(&Default::default(), 5).unwrap(),
            &Default::default(),
            5,
        )
        .unwrap();
        let b = Building::new(scene.plan.clone(), BuildingParams::default()).unwrap();
        let r = Renderer::new(&scene, CameraParams::default()).unwrap();
        let (w, h) = (256, 64);
        let p = b.rooms()[0].anchor;
        let (mut a, mut bimg) = (Image::new(w, h), Image::new(w, h));
        let yaw = 0.3;
        r.panorama(Pose { x: p[0], y: p[1], yaw }, w, h, &mut a);
        for c in [1usize, 17, 64, 200] {
            r.panorama(
                Pose { x: p[0], y: p[1], yaw: yaw + std::f64::consts::TAU * c as f64 / w as f64 },
                w,
                h,
                &mut bimg,
            );
            let mut differ = 0;
            for k in 0..w {
                for v in 0..h {
                    if bimg.pixel(k, v) != a.pixel((k + c) % w, v) {
                        differ += 1;
                    }
                }
            }
            // Equal but for float rounding of the bearing at texture and edge boundaries.
            assert!(differ * 1000 <= w * h, "shift {c}: {differ} pixels differ");
        }
    }

    #[test]
    fn photometric_jitter_scales_channels() {
        let mut img = Image { width: 1, height: 1, data: vec![100, 100, 100] };
        Photometric { gain: [1.2, 1.0, 0.5] }.apply(&mut img);
        assert_eq!(img.data, vec![120, 100, 50]);
    }
}
