//! Renders one photo-like equirectangular panorama with its per-column layout drawn in (floor
//! boundary red, ceiling boundary blue): `cargo run -p vfnav-sim --example photo_render -- SEED OUT.png`.
#![allow(clippy::unwrap_used, clippy::print_stdout)]
use rand::SeedableRng;
use vfnav_floorplan::{Building, RayCaster};
use vfnav_sim::photo::{CameraEffects, column_layout, random_camera, realism, realistic_scene};
use vfnav_sim::{FurnishParams, Image, Pose, Renderer, furnish, generate_house, save_png};

fn main() {
    let mut args = std::env::args().skip(1);
    let seed: u64 = args.next().unwrap_or_else(|| "7".into()).parse().unwrap();
    let out = args.next().unwrap_or_else(|| "photo.png".into());
    let plan = generate_house(&Default::default(), seed).unwrap();
    let scene = realistic_scene(&furnish(&plan, &FurnishParams::default(), seed).unwrap(), seed);
    let b = Building::new(scene.plan.clone(), Default::default()).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let cam = random_camera(&mut rng, 180.0);
    let r = Renderer::new(&scene, cam).unwrap().with_realism(realism(&b, seed));
    let (w, h) = (512, 256);
    let mut img = Image::new(w, h);
    let p = b.rooms()[0].anchor;
    r.panorama(Pose { x: p[0], y: p[1], yaw: 0.0 }, w, h, &mut img);
    CameraEffects::random(&mut rng, w, 3.0).apply(&mut img, 180.0);
    let lay = column_layout(&RayCaster::new(&scene.plan), p, 0.0, w, 30.0, &mut Vec::new());
    for (c, l) in lay.iter().enumerate() {
        let row = |e: f64| ((h as f64 * 0.5 - e.to_degrees() * h as f64 / 180.0) as usize).min(h - 1);
        let f = row(-(cam.height_m / l.floor_m).atan());
        let u = row(((cam.wall_height_m - cam.height_m) / l.ceiling_m).atan());
        img.data[(f * w + c) * 3..(f * w + c) * 3 + 3].copy_from_slice(&[255, 0, 0]);
        img.data[(u * w + c) * 3..(u * w + c) * 3 + 3].copy_from_slice(&[0, 0, 255]);
    }
    println!("camera {:.2} m, ceiling {:.2} m", cam.height_m, cam.wall_height_m);
    save_png(&img, &out).unwrap();
}
