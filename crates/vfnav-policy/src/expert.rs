//! A shortest-path expert on the geodesic distance field: the teacher of the DAgger warm start.

use vfnav_sim::{Action, DistanceField, NavGrid, Pose, wrap_angle};

/// The expert's action at `pose` towards the goal of `field`: STOP within `stop_m` of the goal
/// (geodesic), else turn towards (or move along) the free direction 0.4 m ahead that lowers the
/// geodesic distance most.
pub fn expert_action(field: &DistanceField, nav: &NavGrid, pose: Pose, stop_m: f64) -> Action {
    let p = [pose.x, pose.y];
    let goal = field.goal();
    if vfnav_floorplan::dist(p, goal) <= stop_m {
        return Action::Stop;
    }
    let mut best = (f64::INFINITY, pose.yaw);
    const DIRS: usize = 72;
    for k in 0..DIRS {
        let a = k as f64 * std::f64::consts::TAU / DIRS as f64;
        let (c, s) = (a.cos(), a.sin());
        let reach = 0.4f64.min(vfnav_floorplan::dist(p, goal));
        let free = (1..=40).all(|m| {
            let t = reach * m as f64 / 40.0;
            nav.is_free([p[0] + t * c, p[1] + t * s])
        });
        if !free {
            continue;
        }
        let v = field.at([p[0] + reach * c, p[1] + reach * s]);
        if v < best.0 {
            best = (v, a);
        }
    }
    if !best.0.is_finite() {
        // Boxed in: turn in place.
        return Action::Left;
    }
    let err = wrap_angle(best.1 - pose.yaw);
    let half_turn = 10f64.to_radians();
    // Forward only if the move along the actual heading is free (the best direction may pass an
    // obstacle corner that the heading, a few degrees off, does not).
    let (c, s) = (pose.yaw.cos(), pose.yaw.sin());
    let ahead_free = (1..=30).all(|m| nav.is_free([p[0] + 0.01 * m as f64 * c, p[1] + 0.01 * m as f64 * s]));
    if err.abs() <= half_turn && ahead_free {
        Action::Forward
    } else if err > 2f64.to_radians() || (err.abs() <= 2f64.to_radians() && !ahead_free) {
        Action::Left
    } else {
        Action::Right
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;
    use vfnav_sim::{Env, EnvConfig, EpisodeParams, HouseParams, World, generate_house, sample_episode};

    #[test]
    fn expert_reaches_goals_in_furnished_houses() {
        let mut successes = 0;
        let mut total = 0;
        for seed in 0..4 {
            let plan = generate_house(&HouseParams::default(), seed).unwrap();
            let world = Arc::new(World::furnished(&plan, seed).unwrap());
            let cfg = EnvConfig { panorama: None, forward: None, ..EnvConfig::default() };
            let mut env = Env::new(world.clone(), cfg, seed);
            for i in 0..5 {
                let ep = sample_episode(&world, seed, i, &EpisodeParams::evaluation()).unwrap();
                let field = world.distance_field(ep.goal).unwrap();
                env.reset(ep).unwrap();
                loop {
                    let a = expert_action(&field, world.nav(), env.observation().pose, 0.2);
                    let r = env.step(a).unwrap();
                    if r.done {
                        successes += usize::from(r.success);
                        break;
                    }
                }
                total += 1;
            }
        }
        assert!(successes * 100 >= total * 90, "expert: {successes} of {total}");
    }
}
