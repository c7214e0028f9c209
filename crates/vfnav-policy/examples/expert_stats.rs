//! Diagnostic: success, SPL and left-right flips of the shortest-path expert in unseen houses.
//! `cargo run --release -p vfnav-policy --example expert_stats -- [EPISODES]`; with `TRACE=K`
//! it also prints every step of episode K (pose, action, aim point, distance left).
#![allow(clippy::print_stdout)]
use std::sync::Arc;

use vfnav_policy::expert::expert_action;
use vfnav_policy::train::make_worlds;
use vfnav_sim::{Action, Env, EnvConfig, EpisodeParams, sample_episode};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let episodes: usize = std::env::args().nth(1).map_or(Ok(64), |s| s.parse())?;
    let worlds = make_worlds(vfnav_policy::train::TEST_HOUSES, 8)?;
    let cfg = EnvConfig { panorama: None, forward: None, max_steps: 500, ..EnvConfig::default() };
    for (name, params) in
        [("short goals", EpisodeParams::short_goals()), ("evaluation", EpisodeParams::evaluation())]
    {
        let (mut succ, mut spl, mut flips, mut steps, mut counts) = (0, 0.0, 0, 0, [0usize; 4]);
        let mut in_sight = 0usize;
        for k in 0..episodes {
            let w = worlds[k % worlds.len()].clone();
            let ep = sample_episode(&w, 99, k as u64, &params)?;
            let geo = ep.geodesic_m;
            let field = vfnav_policy::expert::expert_field(w.nav(), ep.goal)?;
            let mut env = Env::new(Arc::clone(&w), cfg, k as u64);
            env.reset(ep)?;
            let mut prev = Action::Stop;
            loop {
                let a = expert_action(&field, w.nav(), env.observation().pose, 0.2);
                counts[a as usize] += 1;
                let o = env.observation().pose;
                let in_view = vfnav_policy::expert::aim_point(&field, w.nav(), [o.x, o.y]);
                in_sight += usize::from(in_view == Some(field.goal()));
                flips += usize::from(matches!(
                    (prev, a),
                    (Action::Left, Action::Right) | (Action::Right, Action::Left)
                ));
                prev = a;
                steps += 1;
                if std::env::var("TRACE").is_ok_and(|v| v == k.to_string()) {
                    println!(
                        "{:.3} {:.3} {:.1} {:?} aim {:?} d {:.2}",
                        o.x,
                        o.y,
                        o.yaw.to_degrees(),
                        a,
                        in_view,
                        field.at([o.x, o.y])
                    );
                }
                let r = env.step(a)?;
                if r.done {
                    if r.success {
                        succ += 1;
                        spl += geo / env.path_m().max(geo);
                    }
                    break;
                }
            }
        }
        println!(
            "{name}: success {:.3}, SPL {:.3}, {steps} steps, L/R flips {flips}, actions [stop fwd left right] {counts:?}",
            succ as f64 / episodes as f64,
            spl / episodes as f64
        );
        println!("  goal in straight sight on {:.3} of steps", in_sight as f64 / steps as f64);
    }
    Ok(())
}
