//! A shortest-path expert on the geodesic distance field: the teacher of the DAgger warm start.

use vfnav_sim::{Action, DistanceField, NavGrid, Pose, wrap_angle};

/// Turn step of the robot the expert plans with (the simulator's nominal turn).
const TURN_RAD: f64 = 10.0 * std::f64::consts::PI / 180.0;

/// The expert's action at `pose` towards the goal of `field`: STOP within `stop_m` of the goal,
/// else the first move towards the best heading among those the robot can face by whole turns
/// (the current heading ± k·10°): the one whose forward step is free and whose point 0.4 m ahead
/// has the lowest geodesic distance. Planning over reachable headings keeps the expert from
/// dithering left-right around a direction it cannot face exactly.
pub fn expert_action(field: &DistanceField, nav: &NavGrid, pose: Pose, stop_m: f64) -> Action {
    let p = [pose.x, pose.y];
    let goal = field.goal();
    let to_goal = vfnav_floorplan::dist(p, goal);
    if to_goal <= stop_m {
        return Action::Stop;
    }
    let reach = 0.4f64.min(to_goal.max(0.05));
    let free_along = |a: f64, len: f64| {
        let (c, s) = (a.cos(), a.sin());
        (1..=40).all(|m| {
            let t = len * m as f64 / 40.0;
            nav.is_free([p[0] + t * c, p[1] + t * s])
        })
    };
    // k = 0, +1, −1, +2, −2, …: on equal values the smaller turn (and then left) wins.
    let mut best: Option<(f64, i32)> = None;
    for n in 0..36 {
        let k: i32 = if n % 2 == 1 { (n + 1) / 2 } else { -(n / 2) };
        let a = wrap_angle(pose.yaw + f64::from(k) * TURN_RAD);
        if !free_along(a, reach.max(0.3)) {
            continue;
        }
        let v = field.at([p[0] + reach * a.cos(), p[1] + reach * a.sin()]);
        // Each turn costs a step: a small penalty prefers fewer turns among near-equal headings.
        let v = v + 0.005 * f64::from(k.abs());
        if v.is_finite() && best.is_none_or(|(bv, _)| v < bv) {
            best = Some((v, k));
        }
    }
    match best {
        Some((_, 0)) => Action::Forward,
        Some((_, k)) if k > 0 => Action::Left,
        Some(_) => Action::Right,
        // Boxed in: turn in place.
        None => Action::Left,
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
