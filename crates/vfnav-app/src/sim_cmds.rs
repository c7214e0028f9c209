//! `vfnav generate-houses`, `vfnav furnish`, `vfnav render`, and `vfnav bench render`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use vfnav_sim::{FurnishParams, HouseParams, Image, Pose, Renderer, Scene, World, furnish, generate_house};

use vfnav_eval::read_plan;

/// Parses `n` comma-separated finite numbers given to option `what` in the form `form`.
fn parse_numbers(s: &str, n: usize, what: &str, form: &str) -> anyhow::Result<Vec<f64>> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("{what} `{s}`: expected {form} (numbers)"))?;
    if v.len() != n || v.iter().any(|x| !x.is_finite()) {
        bail!("{what} `{s}`: expected {n} finite numbers {form}");
    }
    Ok(v)
}

/// Parses `X,Y,YAW_DEG` into a pose (yaw converted to radians).
pub fn parse_pose(s: &str) -> anyhow::Result<Pose> {
    parse_pose_of(s, "--pose")
}

fn parse_pose_of(s: &str, what: &str) -> anyhow::Result<Pose> {
    let v = parse_numbers(s, 3, what, "X,Y,YAW_DEG")?;
    Ok(Pose { x: v[0], y: v[1], yaw: v[2].to_radians() })
}

/// Writes `count` procedural houses with seeds `seed..seed + count` into `out`.
pub fn generate_houses(count: usize, seed: u64, out: &Path) -> anyhow::Result<()> {
    generate(count, seed, out, &|s| Ok(generate_house(&HouseParams::default(), s)?), "houses")
}

/// Writes `count` office floors (`vfnav_sim::generate_office`) from seed `seed` on into `out`,
/// with at most `max_rooms` rooms and `max_extent_m` a side (the defaults' 80 and 100 m give the
/// benchmark's floors; larger values give floors of several thousand m² for `bench score`).
pub fn generate_buildings(
    count: usize,
    seed: u64,
    out: &Path,
    max_rooms: usize,
    max_extent_m: f64,
) -> anyhow::Result<()> {
    let defaults = vfnav_sim::OfficeParams::default();
    if !(defaults.min_rooms..=200).contains(&max_rooms) {
        bail!("--max-rooms must be {} ..= 200, not {max_rooms}", defaults.min_rooms);
    }
    if !(max_extent_m.is_finite() && (defaults.min_extent_m + 15.0..=200.0).contains(&max_extent_m)) {
        bail!("--max-extent-m must be {} ..= 200 m, not {max_extent_m}", defaults.min_extent_m + 15.0);
    }
    let params = vfnav_sim::OfficeParams { max_rooms, max_extent_m, ..defaults };
    generate(count, seed, out, &|s| Ok(vfnav_sim::generate_office(&params, s)?), "floors")
}

fn generate(
    count: usize,
    seed: u64,
    out: &Path,
    make: &dyn Fn(u64) -> anyhow::Result<vfnav_floorplan::FloorPlan>,
    what: &str,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    for s in seed..seed + count as u64 {
        let plan = make(s)?;
        let path = out.join(format!("{}.json", plan.name));
        plan.write(&path)?;
        println!(
            "{}: {} rooms, {} doors, {} windows",
            path.display(),
            plan.rooms.len(),
            plan.doors.len(),
            plan.windows.len()
        );
    }
    if (vfnav_sim::EVAL_SEEDS.start..vfnav_sim::EVAL_SEEDS.end).contains(&seed) {
        println!("(seeds in the evaluation range: do not train on these {what})");
    }
    Ok(())
}

/// Furnishes a plan and writes the scene.
pub fn furnish_cmd(
    plan: &Path,
    seed: u64,
    density: f64,
    style: vfnav_sim::FurnishStyle,
    out: &Path,
) -> anyhow::Result<()> {
    let plan = read_plan(plan)?;
    let scene = furnish(&plan, &FurnishParams { density, style, ..FurnishParams::default() }, seed)?;
    vfnav_eval::ensure_parent(out)?;
    scene.write(out)?;
    println!(
        "{}: {} pieces of furniture in {} rooms",
        out.display(),
        scene.furniture.len(),
        scene.materials.rooms.len()
    );
    Ok(())
}

/// The scene from `--scene`, or `--plan` furnished from `--seed`.
pub fn load_scene(plan: Option<&Path>, scene: Option<&Path>, seed: u64) -> anyhow::Result<Scene> {
    match (plan, scene) {
        (_, Some(s)) => Scene::read(s).with_context(|| format!("reading scene {}", s.display())),
        (Some(p), None) => Ok(furnish(&read_plan(p)?, &FurnishParams::default(), seed)?),
        (None, None) => bail!("give --plan PLAN.json (with --seed) or --scene SCENE.json"),
    }
}

/// Renders a panorama (and optionally the forward view) at a pose.
pub fn render(
    scene: Scene,
    pose: Pose,
    size: (usize, usize),
    out: &Path,
    forward: Option<PathBuf>,
) -> anyhow::Result<()> {
    let world = World::from_scene(scene)?;
    if world.building().room_near([pose.x, pose.y], 0.3).is_none() {
        bail!("pose ({:.2}, {:.2}) is not inside the building", pose.x, pose.y);
    }
    if size.0 == 0 || size.1 == 0 || size.0 > 8192 || size.1 > 8192 {
        bail!("image size {}x{} must be 1..=8192 on each side", size.0, size.1);
    }
    let mut img = Image::new(size.0, size.1);
    world.renderer().panorama(pose, size.0, size.1, &mut img);
    vfnav_sim::save_png(&img, out)?;
    println!("{}: panorama {}x{}", out.display(), size.0, size.1);
    if let Some(f) = forward {
        let mut fwd = Image::new(64, 64);
        world.renderer().forward(pose, 64, 64, &mut fwd);
        vfnav_sim::save_png(&fwd, &f)?;
        println!("{}: forward view 64x64", f.display());
    }
    Ok(())
}

/// Measures single-thread rendering speed on a plan; prints one JSON object.
pub fn bench_render(plan: &Path, size: (usize, usize), seconds: f64, json: bool) -> anyhow::Result<()> {
    let plan = read_plan(plan)?;
    let world = World::furnished(&plan, 0)?;
    let poses: Vec<Pose> = world
        .building()
        .rooms()
        .iter()
        .map(|r| Pose { x: r.anchor[0], y: r.anchor[1], yaw: 0.3 })
        .filter(|p| world.nav().is_free([p.x, p.y]))
        .collect();
    if poses.is_empty() {
        bail!("no room of {} has space for the robot", plan.name);
    }
    let measure = |r: &Renderer, panoramic: bool, w: usize, h: usize| {
        let mut img = Image::new(w, h);
        let start = Instant::now();
        let mut n = 0usize;
        while start.elapsed().as_secs_f64() < seconds || n < 10 {
            let p = poses[n % poses.len()];
            let p = Pose { yaw: p.yaw + n as f64 * 0.1, ..p };
            if panoramic {
                r.panorama(p, w, h, &mut img);
            } else {
                r.forward(p, w, h, &mut img);
            }
            n += 1;
        }
        n as f64 / start.elapsed().as_secs_f64()
    };
    let pano = measure(world.renderer(), true, size.0, size.1);
    let fwd = measure(world.renderer(), false, 64, 64);
    // Environment steps (forward camera only, as in policy training), random actions.
    let world = std::sync::Arc::new(world);
    let cfg = vfnav_sim::EnvConfig { panorama: None, ..vfnav_sim::EnvConfig::default() };
    let mut env = vfnav_sim::Env::new(world.clone(), cfg, 0);
    let params = vfnav_sim::EpisodeParams::short_goals();
    let start = Instant::now();
    let mut steps = 0usize;
    let mut episode = 0u64;
    while start.elapsed().as_secs_f64() < seconds || steps < 10 {
        if env.is_done() {
            env.reset(vfnav_sim::sample_episode(&world, 0, episode, &params)?)?;
            episode += 1;
        }
        let a = [
            vfnav_sim::Action::Forward,
            vfnav_sim::Action::Left,
            vfnav_sim::Action::Forward,
            vfnav_sim::Action::Right,
        ];
        env.step(a[steps % 4])?;
        steps += 1;
    }
    let env_rate = steps as f64 / start.elapsed().as_secs_f64();
    let report = serde_json::json!({
        "env_steps_per_second_per_core": env_rate.round(),
        "plan": plan.name,
        "width": size.0,
        "height": size.1,
        "panoramas_per_second_per_core": pano.round(),
        "forward_64x64_per_second_per_core": fwd.round(),
        "furniture": world.scene().furniture.len(),
    });
    if json {
        println!("{report}");
    } else {
        println!("{}", serde_json::to_string_pretty(&report)?);
    }
    Ok(())
}

/// Parses `X,Y` (metres) given to option `what`.
pub fn parse_point(s: &str, what: &str) -> anyhow::Result<[f64; 2]> {
    let v = parse_numbers(s, 2, what, "X,Y")?;
    Ok([v[0], v[1]])
}

/// `vfnav navigate`: one episode from `--from` to `--to`.
pub fn navigate(a: crate::cli::NavigateArgs) -> anyhow::Result<()> {
    let from = parse_pose_of(&a.from, "--from")?;
    let to = parse_point(&a.to, "--to")?;
    let job = vfnav_eval::NavigateJob {
        plan: a.plan,
        scene: a.scene,
        from,
        to,
        method: a.method,
        init: a.init,
        models: a.models,
        seed: a.seed,
        max_steps: a.max_steps,
        max_steps_per_m: a.max_steps_per_m,
        config: vfnav_eval::config::RunConfig::read_or_default(a.config.as_deref())?,
        out: a.out,
    };
    let done = vfnav_eval::navigate(&job)?;
    println!("{}", done.caption.join("; "));
    for f in &done.files {
        println!("wrote {}", f.display());
    }
    Ok(())
}
