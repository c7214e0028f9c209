//! Diagnostic: one expert trajectory, per-step truth vs CANN estimate, heading scores.
#![allow(clippy::print_stdout, clippy::unwrap_used)]
use std::sync::Arc;
use vfnav_cann::{Grid, Localizer, LocalizerParams, Odometry, Pose as CPose, Scores};
use vfnav_descriptor::ScoreMap;
use vfnav_descriptor::torch::{Encoders, default_cache_dir};
use vfnav_sim::{Action, Env, EnvConfig, EpisodeParams, sample_episode};

fn main() {
    let plan = vfnav_floorplan::FloorPlan::read(std::env::args().nth(1).unwrap()).unwrap();
    let enc = Encoders::load(std::path::Path::new("fixtures/models")).unwrap();
    let ctx =
        vfnav_eval::episode::PlanContext::new(&plan, 5, Some(&enc), Some(&default_cache_dir())).unwrap();
    let map = ctx.map.descriptors().unwrap();
    let g = map.spec();
    let grid = Grid { x0: g.x0, y0: g.y0, res_m: g.res, nx: g.nx, ny: g.ny };
    let ep = sample_episode(&ctx.world, 5, 0, &EpisodeParams::evaluation()).unwrap();
    let field = vfnav_policy::expert::expert_field(ctx.world.nav(), ep.goal).unwrap();
    let cfg = EnvConfig { panorama: Some((256, 64)), forward: None, ..EnvConfig::default() };
    let mut env = Env::new(Arc::clone(&ctx.world), cfg, 1);
    env.reset(ep).unwrap();
    let s0 = env.observation().pose;
    let mut loc = Localizer::new(grid, LocalizerParams::default(), Some(ctx.map.mask().to_vec())).unwrap();
    loc.init_known(CPose { x: s0.x, y: s0.y, yaw: s0.yaw }).unwrap();
    let mut sm = ScoreMap::zeros(g, map.v);
    for t in 0..400 {
        let a = vfnav_policy::expert::expert_action(&field, ctx.world.nav(), env.observation().pose, 0.2);
        if a == Action::Stop {
            break;
        }
        env.step(a).unwrap();
        let o = env.observation();
        let d = enc.describe(o.panorama.as_ref().unwrap()).unwrap();
        map.score_window(&d, 0, g.nx, 0, g.ny, &mut sm).unwrap();
        let (ti, tj) = grid.to_cell(o.pose.x, o.pose.y);
        let hs = sm.heading_scores(ti, tj, 3.0);
        let best_k = (0..hs.len()).max_by(|&a, &b| hs[a].total_cmp(&hs[b])).unwrap();
        let gs = sm.grid_scores();
        let bc = (0..gs.len()).max_by(|&a, &b| gs[a].total_cmp(&gs[b])).unwrap();
        let (bi, bj) = (bc % g.nx, bc / g.nx);
        let tc = (tj.round() as usize) * g.nx + ti.round() as usize;
        let e = loc
            .step(
                Odometry { d_m: o.odometry.d, theta_rad: o.odometry.theta, alpha_rad: o.odometry.alpha },
                Some(Scores { nx: g.nx, ny: g.ny, v: sm.v, values: &sm.values }),
            )
            .unwrap();
        println!(
            "t {t:2} {:?} truth ({:.2},{:.2},{:5.1}°) est ({:.2},{:.2},{:5.1}°) conf {:.2} | truth-cell score {:.3} best {:.3} at ({:.2},{:.2}) | hd best k {best_k} ({:.0}°) scores min {:.3} max {:.3}",
            a,
            o.pose.x,
            o.pose.y,
            o.pose.yaw.to_degrees(),
            e.x,
            e.y,
            e.yaw.to_degrees(),
            e.confidence,
            gs[tc],
            gs[bc],
            grid.to_point(bi as f64, bj as f64).0,
            grid.to_point(bi as f64, bj as f64).1,
            best_k as f64 * 22.5,
            hs.iter().copied().fold(1.0, f32::min),
            hs.iter().copied().fold(0.0, f32::max)
        );
    }
}
