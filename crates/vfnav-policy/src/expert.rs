//! A shortest-path expert on the geodesic distance field (pure pursuit of the shortest path):
//! the teacher of the behaviour-cloning warm start.

use vfnav_floorplan::Point;
use vfnav_sim::{Action, DistanceField, NavGrid, Pose, wrap_angle};

/// Turn step of the robot the expert plans with (the simulator's nominal turn).
const TURN_RAD: f64 = 10.0 * std::f64::consts::PI / 180.0;
/// How far along the shortest path the expert looks for its aim point, metres.
const LOOKAHEAD_M: f64 = 1.5;
/// A forward step of the robot, metres (the simulator's nominal step).
const STEP_M: f64 = 0.25;

/// Clearance the expert's paths keep from obstacles where there is room, metres.
pub const EXPERT_MARGIN_M: f64 = 0.3;
/// Extra cost per metre right next to an obstacle (falling linearly to 0 at the margin).
pub const EXPERT_WEIGHT: f64 = 3.0;

/// The field the expert follows to `goal`: geodesic costs that grow near obstacles
/// ([`NavGrid::clearance_field`]), so that its paths stay off door frames and furniture.
pub fn expert_field(nav: &NavGrid, goal: Point) -> vfnav_sim::Result<DistanceField> {
    nav.clearance_field(goal, EXPERT_MARGIN_M, EXPERT_WEIGHT)
}

/// Whether the straight segment `a → b` keeps the robot's centre in free space (sampled every
/// centimetre, as the simulator checks a forward move).
fn segment_free(nav: &NavGrid, a: Point, b: Point) -> bool {
    let n = (vfnav_floorplan::dist(a, b) / 0.01).ceil().max(1.0) as usize;
    (1..=n).all(|m| {
        let t = m as f64 / n as f64;
        nav.is_free([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])])
    })
}

/// The expert's aim point from `p`: the goal when the straight line to it is free, else the
/// farthest point of the shortest path within [`LOOKAHEAD_M`] that can be reached in a straight
/// line (pure pursuit; the path's first [`STEP_M`] is taken even when the robot stands so close
/// to an obstacle that the straight line grazes it). `None` when `p` is cut off from the goal.
pub fn aim_point(field: &DistanceField, nav: &NavGrid, p: Point) -> Option<Point> {
    let goal = field.goal();
    if segment_free(nav, p, goal) {
        return Some(goal);
    }
    let path = field.path_from(p, LOOKAHEAD_M);
    let mut aim = *path.first()?;
    let mut along = 0.0;
    let mut last = p;
    for &q in &path {
        along += vfnav_floorplan::dist(last, q);
        last = q;
        if along > STEP_M && !segment_free(nav, p, q) {
            break;
        }
        aim = q;
    }
    Some(aim)
}

/// The expert's action at `pose` towards the goal of `field`: STOP within `stop_m` of the goal,
/// else turn towards the [`aim_point`] while it lies more than half a turn off the heading, else
/// forward; headings whose next step is blocked are skipped. Where the goal is in sight the
/// action is a function of the goal's bearing alone, the way a policy that sees the relative goal
/// can copy it; round corners and through doors it follows the shortest path. `field` is the
/// goal's [`expert_field`].
pub fn expert_action(field: &DistanceField, nav: &NavGrid, pose: Pose, stop_m: f64) -> Action {
    let p = [pose.x, pose.y];
    if vfnav_floorplan::dist(p, field.goal()) <= stop_m {
        return Action::Stop;
    }
    let Some(aim) = aim_point(field, nav, p) else {
        // Cut off from the goal: turn in place.
        return Action::Left;
    };
    let to_aim = (aim[1] - p[1]).atan2(aim[0] - p[0]);
    let reach = STEP_M.min(vfnav_floorplan::dist(p, aim)).max(0.05);
    // A little more than half a turn, so that one turn never overshoots into the opposite turn.
    let tol = 0.5 * TURN_RAD + 0.01;
    // Among the headings the robot can face by whole turns (k = 0, +1, −1, +2, …) whose next
    // step is free, the one closest to the aim; the current heading counts as on target within
    // `tol`. A blocked heading is never chosen, so turning away from an obstacle is not undone
    // by the next step.
    let mut best: Option<(f64, i32)> = None;
    for n in 0..36 {
        let k: i32 = if n % 2 == 1 { (n + 1) / 2 } else { -(n / 2) };
        let a = wrap_angle(pose.yaw + f64::from(k) * TURN_RAD);
        if !segment_free(nav, p, [p[0] + reach * a.cos(), p[1] + reach * a.sin()]) {
            continue;
        }
        let off = wrap_angle(a - to_aim).abs();
        let off = if k == 0 && off <= tol { 0.0 } else { off } + 1e-3 * f64::from(k.abs());
        if best.is_none_or(|(b, _)| off < b) {
            best = Some((off, k));
        }
    }
    match best {
        Some((_, 0)) => Action::Forward,
        Some((_, k)) if k < 0 => Action::Right,
        // Left, or boxed in: turn in place.
        _ => Action::Left,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;
    use vfnav_sim::{Env, EnvConfig, EpisodeParams, HouseParams, World, generate_house, sample_episode};

    #[test]
    fn expert_reaches_goals_in_furnished_houses() {
        let (mut successes, mut total, mut flips, mut steps) = (0, 0, 0, 0);
        for seed in 0..4 {
            let plan = generate_house(&HouseParams::default(), seed).unwrap();
            let world = Arc::new(World::furnished(&plan, seed).unwrap());
            let cfg = EnvConfig { panorama: None, forward: None, ..EnvConfig::default() };
            let mut env = Env::new(world.clone(), cfg, seed);
            for i in 0..5 {
                let ep = sample_episode(&world, seed, i, &EpisodeParams::evaluation()).unwrap();
                let field = expert_field(world.nav(), ep.goal).unwrap();
                env.reset(ep).unwrap();
                let mut prev = Action::Stop;
                loop {
                    let a = expert_action(&field, world.nav(), env.observation().pose, 0.2);
                    flips += usize::from(matches!(
                        (prev, a),
                        (Action::Left, Action::Right) | (Action::Right, Action::Left)
                    ));
                    (prev, steps) = (a, steps + 1);
                    let r = env.step(a).unwrap();
                    if r.done {
                        successes += usize::from(r.success);
                        break;
                    }
                }
                total += 1;
            }
        }
        assert!(successes * 100 >= total * 95, "expert: {successes} of {total}");
        // No dithering: a right turn straight after a left one (or back) is rare (actuation noise).
        assert!(flips * 25 < steps, "{flips} left-right flips in {steps} steps");
    }

    #[test]
    fn in_sight_the_action_is_a_function_of_the_bearing() {
        let nav = crate::testing::empty_room();
        let field = expert_field(&nav, [5.0, 3.0]).unwrap();
        let at = |yaw_deg: f64| {
            expert_action(&field, &nav, Pose { x: 1.0, y: 3.0, yaw: yaw_deg.to_radians() }, 0.2)
        };
        // The goal lies at bearing −yaw.
        assert_eq!(at(0.0), Action::Forward);
        assert_eq!(at(4.0), Action::Forward);
        assert_eq!(at(-4.0), Action::Forward);
        assert_eq!(at(8.0), Action::Right);
        assert_eq!(at(-8.0), Action::Left);
        assert_eq!(at(-120.0), Action::Left);
        assert_eq!(at(120.0), Action::Right);
        let near = expert_action(&field, &nav, Pose { x: 4.85, y: 3.0, yaw: 2.0 }, 0.2);
        assert_eq!(near, Action::Stop);
        // Facing the wall right behind the robot: it turns instead of bumping.
        let cornered = expert_action(&field, &nav, Pose { x: 0.25, y: 3.0, yaw: std::f64::consts::PI }, 0.2);
        assert_ne!(cornered, Action::Forward);
    }
}
