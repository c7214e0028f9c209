//! The 2.5D renderer: one ray per image column through walls, windows, door openings and
//! furniture, painted far to near; floor and ceiling shaded by distance.
//!
//! Panorama column `c` of `W` looks at bearing `2π·c/W` counter-clockwise from the heading
//! (column 0 straight ahead, `W/4` to the left). Rows follow a pinhole vertical projection with a
//! 90° field of view: row `v` of `H` sees elevation `atan((H/2 − v − 0.5) / (H/2))`.

use std::path::Path;

use rand::Rng;
use vfnav_floorplan::{Building, BuildingParams, Point, SegmentIndex, SlabKind, slabs};

pub use vfnav_core::Image;

use crate::error::{Result, SimError};
use crate::robot::Pose;
use crate::scene::{Look, Rgb, Scene, Texture};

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
}

impl Default for CameraParams {
    fn default() -> Self {
        Self {
            height_m: 1.0,
            wall_height_m: 2.6,
            door_height_m: 2.1,
            window_m: [0.9, 2.1],
            max_range_m: 60.0,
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
        Ok(Self {
            index: SegmentIndex::new(&segments, 0.5),
            segs,
            floor: mats.floor,
            ceiling: mats.ceiling,
            window: mats.window,
            door: mats.door,
            cam,
        })
    }

    /// The camera parameters.
    pub fn camera(&self) -> &CameraParams {
        &self.cam
    }

    fn background(&self, h: usize, f: f64) -> Vec<Rgb> {
        let ch = self.cam.height_m;
        let up = self.cam.wall_height_m - ch;
        (0..h)
            .map(|v| {
                let tan = (h as f64 * 0.5 - v as f64 - 0.5) / f;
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
        bg: &[Rgb],
        hits: &mut Vec<(f64, u32)>,
        col: &mut [Rgb],
    ) {
        col.copy_from_slice(bg);
        let dir = [bearing.cos(), bearing.sin()];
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
            let top = half - f * (seg.z[1] as f64 - ch) / depth;
            let bottom = half - f * (seg.z[0] as f64 - ch) / depth;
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
            for v in v0..=v1 {
                let z = ch + (half - v as f64) / f * depth;
                let (base, tex) = match seg.surface {
                    Surface::Window if z >= self.cam.window_m[0] && z < self.cam.window_m[1] => {
                        (self.window, 1.0)
                    }
                    Surface::Door if z < self.cam.door_height_m => (self.door, 1.0),
                    Surface::Furniture => (seg.color, if (seg.z[1] as f64 - z) < 0.04 { 0.7 } else { 1.0 }),
                    _ => (seg.color, texture(&seg.look, u, z)),
                };
                let k = shade * tex;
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
        let bg = self.background(height, f);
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
            self.column(origin, bearing, depth_scale, f, height, &bg, &mut hits, &mut col);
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
