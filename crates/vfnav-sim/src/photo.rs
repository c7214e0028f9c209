//! Photo-like scenes and cameras for models that must work on real photographs: materials as
//! real homes have them, [`Realism`] for the renderer, a random camera (height, ceiling, roll and
//! pitch), camera effects (exposure, white balance, noise, blur, vignetting, stitching seams), and
//! the per-column layout labels the simulator knows exactly: where the floor and the ceiling meet
//! the walls.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vfnav_floorplan::{Building, HitKind, Point, RayCaster};

use crate::render::{CameraParams, FloorPattern, Image, Projection, Realism};
use crate::scene::{Look, Materials, Rgb, Scene, Texture};

fn pick(rng: &mut ChaCha8Rng, palette: &[Rgb], jitter: i32) -> Rgb {
    let c = palette[rng.random_range(0..palette.len())];
    std::array::from_fn(|k| (c[k] as i32 + rng.random_range(-jitter..=jitter)).clamp(0, 255) as u8)
}

/// Painted walls: whites, creams, greys and pastels.
const WALLS: &[Rgb] = &[
    [245, 245, 240],
    [238, 232, 218],
    [250, 246, 232],
    [228, 228, 226],
    [236, 226, 208],
    [214, 226, 232],
    [230, 238, 224],
    [242, 224, 218],
    [224, 218, 236],
    [200, 196, 190],
    [240, 236, 226],
];
/// Floors: woods, carpets, tiles, concrete.
const FLOORS: &[Rgb] = &[
    [150, 110, 70],
    [176, 136, 92],
    [120, 84, 54],
    [196, 170, 132],
    [140, 136, 130],
    [200, 196, 188],
    [96, 90, 86],
    [170, 160, 150],
    [210, 204, 192],
    [110, 100, 94],
];
/// Doors: white paint, woods, greys.
const DOORS: &[Rgb] = &[[240, 238, 232], [150, 108, 70], [120, 84, 52], [200, 196, 190], [96, 74, 58]];
/// Furniture: fabrics, woods, whites, blacks, metals.
const FURNITURE: &[Rgb] = &[
    [90, 90, 96],
    [150, 110, 72],
    [236, 232, 224],
    [40, 40, 44],
    [120, 130, 140],
    [170, 150, 120],
    [80, 96, 120],
    [130, 70, 60],
    [200, 190, 170],
    [70, 60, 50],
    [180, 180, 184],
];

/// `scene` with materials as real homes have them: painted walls (mostly plain), floors of wood,
/// carpet, tile or concrete, white or wooden doors, bright glass, furniture in fabrics and woods.
pub fn realistic_scene(scene: &Scene, seed: u64) -> Scene {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5048_4f54_4f00_0001);
    let look = |rng: &mut ChaCha8Rng| Look {
        wall: pick(rng, WALLS, 8),
        texture: match rng.random_range(0..10) {
            0 => Texture::Wainscot { height_m: rng.random_range(0.8..1.1) },
            1 => Texture::Tiles { period_m: rng.random_range(0.2..0.4) },
            _ => Texture::Plain,
        },
        contrast: rng.random_range(0.03..0.15),
    };
    let mut out = scene.clone();
    let house = look(&mut rng);
    out.materials = Materials {
        rooms: scene
            .materials
            .rooms
            .iter()
            .map(|_| if rng.random_bool(0.6) { house } else { look(&mut rng) })
            .collect(),
        other: house,
        floor: pick(&mut rng, FLOORS, 12),
        ceiling: pick(&mut rng, &[[250, 250, 248], [240, 238, 232], [232, 232, 232]], 5),
        door: pick(&mut rng, DOORS, 10),
        window: pick(&mut rng, &[[235, 242, 250], [210, 225, 240], [250, 250, 250], [190, 205, 185]], 10),
    };
    for f in &mut out.furniture {
        f.color = pick(&mut rng, FURNITURE, 14);
    }
    out
}

/// Random photo-like appearance for `building`: a floor pattern, a light near each room's anchor,
/// bright windows, a few sunlit patches, darkened corners.
pub fn realism(building: &Building, seed: u64) -> Realism {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5048_4f54_4f00_0002);
    let floor = match rng.random_range(0..4) {
        0 => FloorPattern::Tiles { period_m: rng.random_range(0.3..0.8) },
        1 => FloorPattern::Carpet,
        2 => FloorPattern::Concrete,
        _ => FloorPattern::Wood { plank_m: rng.random_range(0.1..0.25) },
    };
    let mut lights = Vec::new();
    let mut sun = Vec::new();
    for r in building.rooms() {
        let p = r.anchor;
        if rng.random_bool(0.7) {
            lights.push((
                [p[0] + rng.random_range(-0.5..0.5), p[1] + rng.random_range(-0.5..0.5)],
                rng.random_range(0.1..0.3),
            ));
        }
        if rng.random_bool(0.25) {
            let c = [p[0] + rng.random_range(-1.0..1.0), p[1] + rng.random_range(-1.0..1.0)];
            sun.push((c, [rng.random_range(0.3..1.0), rng.random_range(0.3..1.0)]));
        }
    }
    Realism {
        floor,
        floor_contrast: rng.random_range(0.05..0.35),
        lights,
        window_gain: rng.random_range(1.1..2.0),
        sun,
        corner_shade: rng.random_range(0.0..0.35),
        skirting: None,
    }
}

/// Fittings real homes have and the plain scenes lack, drawn from `seed`: a skirting board for
/// [`Realism::skirting`] (white, wood or dark, 5–15 cm; none in one of six) and, in half of the
/// plan's open doors, a hinged leaf of `door_height_m` swung 20–110° from its wall into one
/// side (a thin box of the doors' colour, furniture to the layout labels: the boundaries run
/// behind it).
pub fn fittings(
    scene: &Scene,
    door_height_m: f64,
    seed: u64,
) -> (Option<(f64, Rgb)>, Vec<crate::scene::Furniture>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5048_4f54_4f00_0003);
    let skirting = if rng.random_bool(1.0 / 6.0) {
        Some((0.0, [0, 0, 0]))
    } else {
        let color = pick(
            &mut rng,
            &[[246, 246, 242], [236, 232, 222], [150, 108, 70], [96, 80, 66], [60, 58, 56]],
            8,
        );
        Some((rng.random_range(0.05..0.15), color))
    };
    let mut leaves = Vec::new();
    for d in scene.plan.doors.iter().filter(|d| d.open) {
        if !rng.random_bool(0.5) {
            continue;
        }
        let (a, b) = if rng.random_bool(0.5) { (d.a, d.b) } else { (d.b, d.a) };
        let w = (b[0] - a[0]).hypot(b[1] - a[1]);
        if w < 0.3 {
            continue;
        }
        let along = (b[1] - a[1]).atan2(b[0] - a[0]);
        let swing =
            rng.random_range(20f64..110.0).to_radians() * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        let phi = along + swing;
        let half = 0.5 * (w - 0.04);
        leaves.push(crate::scene::Furniture {
            kind: crate::scene::FurnitureKind::Cabinet,
            shape: crate::scene::Shape::Box {
                center: [a[0] + (half + 0.02) * phi.cos(), a[1] + (half + 0.02) * phi.sin()],
                half_extents: [half, 0.02],
                yaw_rad: phi,
            },
            height_m: door_height_m,
            color: scene.materials.door,
        });
    }
    (skirting, leaves)
}

/// A random camera for training: height 0.3–1.8 m, ceiling 2.2–3.2 m, doors 2.0–2.2 m (below the
/// ceiling), an equirectangular panorama of `vfov_deg`.
pub fn random_camera(rng: &mut impl Rng, vfov_deg: f64) -> CameraParams {
    let wall = rng.random_range(2.2..3.2);
    let door = rng.random_range(2.0f64..2.2).min(wall - 0.1);
    CameraParams {
        height_m: rng.random_range(0.3..1.8),
        wall_height_m: wall,
        door_height_m: door,
        window_m: [rng.random_range(0.5..1.0), rng.random_range(1.9f64..2.3).min(wall - 0.05)],
        projection: Projection::Equirect { vfov_deg },
        ..CameraParams::default()
    }
}

/// What a real camera does to a picture, drawn at random.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraEffects {
    /// Exposure gain.
    pub exposure: f32,
    /// Gamma.
    pub gamma: f32,
    /// White balance gains per channel.
    pub white: [f32; 3],
    /// Sensor noise, grey levels (σ).
    pub noise: f32,
    /// Passes of a 3 × 3 box blur (0: none).
    pub blur: usize,
    /// Vignetting towards the top and bottom rows, in [0, 1].
    pub vignette: f32,
    /// A stitching seam: its column and brightness step.
    pub seam: Option<(usize, f32)>,
    /// Roll and pitch of the camera, radians (small): column `c` is shifted vertically by
    /// `pitch·cos(bearing) + roll·sin(bearing)`.
    pub tilt: [f32; 2],
    /// Generator seed of the noise.
    pub seed: u64,
}

impl CameraEffects {
    /// No effect at all: pictures pass unchanged (a start for a fixed effect, as
    /// `CameraEffects { exposure: 0.5, ..CameraEffects::none() }`).
    pub fn none() -> Self {
        Self {
            exposure: 1.0,
            gamma: 1.0,
            white: [1.0; 3],
            noise: 0.0,
            blur: 0,
            vignette: 0.0,
            seam: None,
            tilt: [0.0, 0.0],
            seed: 0,
        }
    }

    /// Random effects: exposure 0.6–1.5, gamma 0.8–1.25, white balance ±12 %, noise 0–6 levels,
    /// blur in a third of the images, vignetting, a seam in a quarter, tilt up to `tilt_deg`.
    pub fn random(rng: &mut impl Rng, width: usize, tilt_deg: f32) -> Self {
        let t = tilt_deg.to_radians();
        Self {
            exposure: rng.random_range(0.6..1.5),
            gamma: rng.random_range(0.8..1.25),
            white: std::array::from_fn(|_| rng.random_range(0.88..1.12)),
            noise: rng.random_range(0.0..6.0),
            blur: if rng.random_bool(0.33) { 1 } else { 0 },
            vignette: rng.random_range(0.0..0.3),
            seam: rng
                .random_bool(0.25)
                .then(|| (rng.random_range(0..width.max(1)), rng.random_range(0.85..1.15))),
            tilt: [rng.random_range(-t..=t), rng.random_range(-t..=t)],
            seed: rng.random(),
        }
    }

    /// The elevation offset of column `c` of `width` from the tilt, radians.
    pub fn tilt_at(&self, c: usize, width: usize) -> f64 {
        let b = std::f64::consts::TAU * c as f64 / width.max(1) as f64;
        self.tilt[0] as f64 * b.cos() + self.tilt[1] as f64 * b.sin()
    }

    /// Applies the effects to an equirectangular `img` of `vfov_deg` in place.
    pub fn apply(&self, img: &mut Image, vfov_deg: f64) {
        let (w, h) = (img.width, img.height);
        if w == 0 || h == 0 {
            return;
        }
        // Tilt: shift each column by its elevation offset (nearest row, edges repeated).
        if self.tilt != [0.0, 0.0] {
            let src = img.data.clone();
            let rows_per_rad = h as f64 / vfov_deg.to_radians();
            for c in 0..w {
                let shift = (self.tilt_at(c, w) * rows_per_rad).round() as i64;
                for v in 0..h {
                    let sv = (v as i64 + shift).clamp(0, h as i64 - 1) as usize;
                    let (d, s) = ((v * w + c) * 3, (sv * w + c) * 3);
                    img.data[d..d + 3].copy_from_slice(&src[s..s + 3]);
                }
            }
        }
        for _ in 0..self.blur {
            let src = img.data.clone();
            for v in 0..h {
                for c in 0..w {
                    let mut acc = [0u32; 3];
                    let mut n = 0;
                    for dv in -1i64..=1 {
                        let vv = v as i64 + dv;
                        if vv < 0 || vv >= h as i64 {
                            continue;
                        }
                        for dc in -1i64..=1 {
                            let cc = (c as i64 + dc).rem_euclid(w as i64) as usize;
                            let k = (vv as usize * w + cc) * 3;
                            for ch in 0..3 {
                                acc[ch] += src[k + ch] as u32;
                            }
                            n += 1;
                        }
                    }
                    let k = (v * w + c) * 3;
                    for ch in 0..3 {
                        img.data[k + ch] = (acc[ch] / n) as u8;
                    }
                }
            }
        }
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        for v in 0..h {
            let e = ((v as f32 + 0.5) / h as f32 - 0.5) * 2.0;
            let vig = 1.0 - self.vignette * e * e;
            for c in 0..w {
                let seam = match self.seam {
                    Some((at, k)) if c >= at => k,
                    _ => 1.0,
                };
                let k = (v * w + c) * 3;
                for ch in 0..3 {
                    let x = img.data[k + ch] as f32 / 255.0 * self.exposure * self.white[ch] * vig * seam;
                    let y = x.clamp(0.0, 1.0).powf(self.gamma) * 255.0
                        + self.noise * (rng.random::<f32>() - 0.5) * 3.46;
                    img.data[k + ch] = y.round().clamp(0.0, 255.0) as u8;
                }
            }
        }
    }
}

/// The layout of one panorama column: the horizontal distances to where the floor meets a wall
/// (through open doorways) and where the ceiling does (open doorways' lintels count), metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColumnLayout {
    /// To the floor's boundary.
    pub floor_m: f64,
    /// To the ceiling's boundary.
    pub ceiling_m: f64,
}

/// Per-column layout of a panorama of `width` columns at `origin` with heading `yaw_rad`, from the
/// plan alone (furniture does not count: it stands in front of the walls), capped at `max_m`.
pub fn column_layout(
    caster: &RayCaster,
    origin: Point,
    yaw_rad: f64,
    width: usize,
    max_m: f64,
    hits: &mut Vec<vfnav_floorplan::Hit>,
) -> Vec<ColumnLayout> {
    (0..width)
        .map(|c| {
            let bearing = yaw_rad + std::f64::consts::TAU * c as f64 / width as f64;
            caster.cast(origin, bearing, max_m, hits);
            let floor_m = hits.iter().find(|h| h.kind != HitKind::OpenDoor).map_or(max_m, |h| h.dist_m);
            let ceiling_m = hits.first().map_or(max_m, |h| h.dist_m);
            ColumnLayout { floor_m, ceiling_m }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn effects_keep_the_size_and_change_the_picture() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut img = Image::new(64, 32);
        img.data.iter_mut().enumerate().for_each(|(i, x)| *x = (i % 251) as u8);
        let before = img.clone();
        CameraEffects::random(&mut rng, 64, 3.0).apply(&mut img, 180.0);
        assert_eq!((img.width, img.height, img.data.len()), (64, 32, 64 * 32 * 3));
        assert_ne!(img, before);
    }

    /// Two 4 × 4 m rooms joined by an open door of 0.9 m in the wall x = 4.
    fn two_rooms() -> Scene {
        use vfnav_floorplan::{Door, FloorPlan, Wall};
        let w = |a: Point, b: Point| Wall { a, b, thickness: 0.1 };
        let plan = FloorPlan {
            name: "two".into(),
            walls: vec![
                w([0.0, 0.0], [8.0, 0.0]),
                w([8.0, 0.0], [8.0, 4.0]),
                w([8.0, 4.0], [0.0, 4.0]),
                w([0.0, 4.0], [0.0, 0.0]),
                w([4.0, 0.0], [4.0, 4.0]),
            ],
            doors: vec![Door { a: [4.0, 1.5], b: [4.0, 2.4], open: true }],
            windows: vec![],
            rooms: vec![],
            ceiling_m: None,
        };
        crate::furnish(&plan, &crate::FurnishParams { density: 0.0, ..Default::default() }, 0).unwrap()
    }

    #[test]
    fn fittings_hinge_leaves_on_a_jamb_and_paint_the_skirting() {
        let scene = two_rooms();
        let mut seen_leaf = false;
        for seed in 0..16 {
            let (skirting, leaves) = fittings(&scene, 2.0, seed);
            let (h, _) = skirting.unwrap();
            assert!(h == 0.0 || (0.05..0.15).contains(&h), "{h}");
            assert!(leaves.len() <= 1);
            for f in &leaves {
                seen_leaf = true;
                let crate::scene::Shape::Box { center, half_extents, yaw_rad } = f.shape else {
                    panic!("{f:?}")
                };
                // One end of the leaf is on a jamb, and it is as wide as the door.
                let ends = [-1.0, 1.0].map(|s| {
                    [
                        center[0] + s * half_extents[0] * yaw_rad.cos(),
                        center[1] + s * half_extents[0] * yaw_rad.sin(),
                    ]
                });
                let near = |p: Point, q: Point| (p[0] - q[0]).hypot(p[1] - q[1]) < 0.05;
                assert!(ends.iter().any(|e| near(*e, [4.0, 1.5]) || near(*e, [4.0, 2.4])), "{ends:?}");
                assert!((2.0 * half_extents[0] + 0.04 - 0.9).abs() < 1e-9);
                // Swung 20–110° off the wall (which runs along y).
                let off = (yaw_rad.sin().abs()).acos().to_degrees();
                assert!((19.9..=90.1).contains(&off), "{off}");
                assert_eq!((f.height_m, f.color), (2.0, scene.materials.door));
            }
        }
        assert!(seen_leaf, "half the doors get a leaf: one in 16 draws at least");
        // The renderer paints the skirting's colour at the foot of the wall, the wall above it.
        let building = Building::new(scene.plan.clone(), vfnav_floorplan::BuildingParams::default()).unwrap();
        let cam =
            CameraParams { projection: Projection::Equirect { vfov_deg: 180.0 }, ..CameraParams::default() };
        let pose = crate::Pose { x: 2.0, y: 2.0, yaw: 0.0 };
        let render = |skirting| {
            let mut re = realism(&building, 1);
            re.skirting = skirting;
            let r = crate::Renderer::for_building(&scene, &building, cam).with_realism(re);
            let mut img = Image::new(256, 128);
            r.panorama(pose, 256, 128, &mut img);
            img
        };
        let red = render(Some((0.3, [250, 0, 0])));
        let plain = render(Some((0.0, [250, 0, 0])));
        // Column 64 looks at the wall 2 m away along +y: its foot (z < 0.3 m) is red.
        let px = |img: &Image, v: usize| {
            let k = (v * 256 + 64) * 3;
            [img.data[k], img.data[k + 1], img.data[k + 2]]
        };
        let foot = (0..128)
            .filter(|&v| {
                let p = px(&red, v);
                p[0] > 120 && p[1] < 30 && p[2] < 30
            })
            .count();
        assert!(foot >= 2, "{foot} red rows");
        assert!((0..128).all(|v| {
            let p = px(&plain, v);
            !(p[0] > 120 && p[1] < 30 && p[2] < 30)
        }));
    }
}
