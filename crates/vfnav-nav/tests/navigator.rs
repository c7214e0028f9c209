//! The navigator driven with dummy modules (no models, no simulator) through a small plan of two
//! rooms: the goals it hands the controller, when it clears the controller's memory, its stop,
//! the watchdog's override, and clear errors for a module set that cannot work.
#![allow(clippy::unwrap_used)]

use std::sync::{Arc, Mutex};

use vfnav_cann::{LocalizerParams, Mode};
use vfnav_core::{Action, ControlInput, Controller, Image, ModuleError, Odometry, Point, Pose, wrap_angle};
use vfnav_floorplan::{Door, FloorPlan, Wall};
use vfnav_nav::{
    DirectGoal, Init, MapLocalizer, Modules, NavError, NavMap, NavOptions, Navigator, Observation,
    TopoPlanner, TruePose, WaypointParams,
};

fn wall(a: Point, b: Point) -> Wall {
    Wall { a, b, thickness: 0.1 }
}

/// A plan of `walls` and `doors`: no windows, the rooms found from the walls, the default ceiling.
fn plan(name: &str, walls: Vec<Wall>, doors: Vec<Door>) -> FloorPlan {
    FloorPlan { name: name.into(), walls, doors, windows: vec![], rooms: vec![], ceiling_m: None }
}

/// Two rooms of 4 × 3 m side by side, one door in the wall between them at x = 4.
fn two_rooms() -> FloorPlan {
    plan(
        "two-rooms",
        vec![
            wall([0.0, 0.0], [8.0, 0.0]),
            wall([8.0, 0.0], [8.0, 3.0]),
            wall([8.0, 3.0], [0.0, 3.0]),
            wall([0.0, 3.0], [0.0, 0.0]),
            wall([4.0, 0.0], [4.0, 3.0]),
        ],
        vec![Door { a: [4.0, 1.1], b: [4.0, 1.9], open: true }],
    )
}

/// What the dummy controller saw: the goal of every call (in the plan) and its resets.
#[derive(Debug, Default)]
struct Log {
    goals: Vec<(f64, f64)>,
    resets: usize,
}

/// Turns towards the goal until it is within 10°, then drives; STOP within 0.3 m (if allowed).
struct Steer {
    log: Arc<Mutex<Log>>,
}

impl Controller for Steer {
    fn reset(&mut self) {
        self.log.lock().unwrap().resets += 1;
    }

    fn act(&mut self, input: &ControlInput<'_>) -> Result<Action, ModuleError> {
        let g = input.goal;
        self.log.lock().unwrap().goals.push((g.rho_m, g.phi_rad));
        Ok(steer(g.rho_m, g.phi_rad))
    }
}

/// Stop within 0.3 m of the goal, turn towards it when it is more than 10° off, else forward.
fn steer(rho_m: f64, phi_rad: f64) -> Action {
    if rho_m < 0.3 {
        Action::Stop
    } else if phi_rad > 10f64.to_radians() {
        Action::Left
    } else if phi_rad < -10f64.to_radians() {
        Action::Right
    } else {
        Action::Forward
    }
}

/// Moves a pose as the robot would, without noise: 0.25 m forward or 10° turns.
fn drive(a: Action) -> Odometry {
    match a {
        Action::Forward => Odometry { d: 0.25, theta: 0.0, alpha: 0.0 },
        Action::Left => Odometry { d: 0.0, theta: 10f64.to_radians(), alpha: 0.0 },
        Action::Right => Odometry { d: 0.0, theta: -10f64.to_radians(), alpha: 0.0 },
        Action::Stop => Odometry::default(),
    }
}

/// Runs `nav` from `start` for at most `max` steps with a perfect robot; returns the decisions'
/// estimates and goals, and the final pose.
fn run(nav: &mut Navigator<'_>, start: Pose, max: usize) -> (Vec<(Pose, Point, Action)>, Pose) {
    let image = Image::new(8, 8);
    let mut pose = start;
    let mut odometry = Odometry::default();
    let mut out = Vec::new();
    for _ in 0..max {
        let obs = Observation {
            panorama: None,
            forward: Some(&image),
            odometry,
            collided: false,
            truth: Some(pose),
        };
        let d = nav.step(&obs).unwrap();
        out.push((d.estimate, d.goal, d.action));
        if d.action == Action::Stop {
            break;
        }
        odometry = drive(d.action);
        pose = odometry.apply(pose);
    }
    (out, pose)
}

#[test]
fn algorithm_1_leads_the_controller_through_the_door_and_stops_at_the_goal() {
    let map = NavMap::new(&two_rooms()).unwrap();
    let log = Arc::new(Mutex::new(Log::default()));
    let opts = NavOptions::default();
    let modules = Modules {
        describer: None,
        pose: Box::new(TruePose),
        planner: Box::new(TopoPlanner::new(&map, opts.planner)),
        controller: Box::new(Steer { log: Arc::clone(&log) }),
    };
    let start = Pose { x: 1.0, y: 1.5, yaw: 0.0 };
    let goal = [7.0, 2.0];
    let mut nav = Navigator::new(modules, goal, start, &opts);
    let (steps, end) = run(&mut nav, start, 200);
    // The first goal is the door's centre; the last is the goal itself.
    assert_eq!(steps[0].1, [4.0, 1.5]);
    assert_eq!(steps.last().unwrap().1, goal);
    // In between, while crossing, a point 0.8 m past the door (the crossing stage).
    assert!(steps.iter().any(|s| (s.1[0] - 4.8).abs() < 1e-9 && (s.1[1] - 1.5).abs() < 1e-9), "{steps:?}");
    // The navigator's own STOP: within `arrive_m` (0.2 m) of the goal, and the controller was not
    // asked for the stop (on the last leg it chooses among the moving actions only).
    assert_eq!(steps.last().unwrap().2, Action::Stop);
    assert!(vfnav_floorplan::dist([end.x, end.y], goal) <= opts.planner.arrive_m + 1e-9, "{end:?}");
    let log = log.lock().unwrap();
    // Reset at the start and at each new short-term goal (door → crossing point → final goal).
    assert!(log.resets >= 3, "{}", log.resets);
    assert_eq!(log.goals.len() as u64, nav.policy_calls());
    // The robot never left the plan's two rooms.
    assert!(steps.iter().all(|s| (0.0..8.0).contains(&s.0.x) && (0.0..3.0).contains(&s.0.y)));
}

#[test]
fn the_watchdog_turns_a_blocked_robot_away() {
    let log = Arc::new(Mutex::new(Log::default()));
    let modules = Modules {
        describer: None,
        pose: Box::new(TruePose),
        planner: Box::new(DirectGoal::default()),
        controller: Box::new(Steer { log: Arc::clone(&log) }),
    };
    let start = Pose { x: 1.0, y: 1.5, yaw: 0.0 };
    let mut nav = Navigator::new(modules, [3.5, 1.5], start, &NavOptions::default());
    let image = Image::new(8, 8);
    // The robot is stuck: every forward command moves it nowhere.
    let mut overridden = Vec::new();
    let mut obs = Observation {
        panorama: None,
        forward: Some(&image),
        odometry: Odometry::default(),
        collided: false,
        truth: Some(start),
    };
    for _ in 0..12 {
        let d = nav.step(&obs).unwrap();
        overridden.push((d.action, d.overridden));
        obs.collided = d.action == Action::Forward;
    }
    // The controller drives forward six times into the obstacle, then the watchdog turns away.
    assert!(overridden[..6].iter().all(|&(a, o)| a == Action::Forward && !o), "{overridden:?}");
    assert!(
        overridden[6..].iter().all(|&(a, o)| o && matches!(a, Action::Left | Action::Right)),
        "{overridden:?}"
    );
    assert_eq!(nav.escapes(), 1);

    // Without the watchdog, the paper's navigator keeps pressing forward.
    let mut opts = NavOptions::default();
    opts.unstick.enabled = false;
    let modules = Modules {
        describer: None,
        pose: Box::new(TruePose),
        planner: Box::new(DirectGoal::default()),
        controller: Box::new(Steer { log }),
    };
    let mut nav = Navigator::new(modules, [3.5, 1.5], start, &opts);
    for _ in 0..12 {
        assert_eq!(nav.step(&obs).unwrap().action, Action::Forward);
    }
}

#[test]
fn dead_reckoning_follows_the_odometry_and_visual_sources_need_their_inputs() {
    let map = NavMap::new(&two_rooms()).unwrap();
    let start = Pose { x: 1.0, y: 1.5, yaw: 0.0 };
    let params = LocalizerParams { mode: Mode::Odometry, ..LocalizerParams::default() };
    let pose = MapLocalizer::new(&map, &params, Init::Known, start).unwrap();
    let log = Arc::new(Mutex::new(Log::default()));
    let modules = Modules {
        describer: None,
        pose: Box::new(pose),
        planner: Box::new(DirectGoal::default()),
        controller: Box::new(Steer { log: Arc::clone(&log) }),
    };
    let mut nav = Navigator::new(modules, [3.0, 1.5], start, &NavOptions::default());
    let (steps, end) = run(&mut nav, start, 40);
    // The estimate of the last decision is where the odometry put the robot, to the grid's cell.
    let last = steps.last().unwrap().0;
    assert!((last.x - end.x).abs() < 0.06 && (last.y - end.y).abs() < 0.06, "{last:?} vs {end:?}");
    assert!(wrap_angle(last.yaw - end.yaw).abs() < 0.05);

    // A visual localizer on a map without descriptors is refused, not run blind.
    let cann = LocalizerParams::default();
    let e = MapLocalizer::new(&map, &cann, Init::Known, start).unwrap_err();
    assert!(e.to_string().contains("map descriptors"), "{e}");
    // Deciding before the first observation is refused.
    let modules = Modules {
        describer: None,
        pose: Box::new(TruePose),
        planner: Box::new(DirectGoal::default()),
        controller: Box::new(Steer { log }),
    };
    let mut nav = Navigator::new(modules, [3.0, 1.5], start, &NavOptions::default());
    assert!(matches!(nav.decide(&Image::new(8, 8)), Err(NavError::Usage(_))));
    // The true-pose source without the true pose is a module error naming the source.
    let obs = Observation {
        panorama: None,
        forward: None,
        odometry: Odometry::default(),
        collided: false,
        truth: None,
    };
    nav.begin(&obs).unwrap();
    let e = nav.observe(&obs).unwrap_err();
    assert!(e.to_string().contains("pose source"), "{e}");
}

/// An L-shaped corridor 20 m along x and 18 m up, with a small room at the top of its vertical
/// arm (door in the wall at y = 20).
fn long_corridor() -> FloorPlan {
    plan(
        "l-corridor",
        vec![
            wall([0.0, 0.0], [20.0, 0.0]),
            wall([20.0, 0.0], [20.0, 23.0]),
            wall([20.0, 23.0], [18.0, 23.0]),
            wall([18.0, 23.0], [18.0, 2.0]),
            wall([18.0, 2.0], [0.0, 2.0]),
            wall([0.0, 2.0], [0.0, 0.0]),
            wall([18.0, 20.0], [20.0, 20.0]),
        ],
        vec![Door { a: [18.5, 20.0], b: [19.5, 20.0], open: true }],
    )
}

/// With intermediate goals, Algorithm 1's far door round the corner is never handed over until it
/// is near and in sight: the controller gets goals within `max_goal_m` that it can see, and
/// follows them round the corner into the room. Without them the first goal is the door,
/// 25 m away behind the corridor's inner corner.
#[test]
fn intermediate_goals_lead_round_a_corridor_corner() {
    let map = NavMap::new(&long_corridor()).unwrap();
    let opts = NavOptions::default();
    assert!(opts.waypoints.enabled, "on by default");
    let start = Pose { x: 1.0, y: 1.0, yaw: 0.0 };
    let goal = [19.0, 22.0];
    let nav_with = |planner: TopoPlanner<'_>| {
        let log = Arc::new(Mutex::new(Log::default()));
        let modules = Modules {
            describer: None,
            pose: Box::new(TruePose),
            planner: Box::new(planner),
            controller: Box::new(Steer { log: Arc::clone(&log) }),
        };
        let mut nav = Navigator::new(modules, goal, start, &opts);
        run(&mut nav, start, 600)
    };
    let (steps, end) = nav_with(TopoPlanner::with_waypoints(&map, opts.planner, opts.waypoints));
    for (est, g, _) in &steps {
        let d = vfnav_floorplan::dist([est.x, est.y], *g);
        assert!(d <= opts.waypoints.max_goal_m + 1e-6, "a goal {d:.1} m away at {est:?}");
        // In sight from the nearest free cell (the robot's centre may stand in the band its
        // radius takes off the walls): never round the corner.
        let grid = map.occupancy();
        let from = grid.center(grid.nearest_free([est.x, est.y], 1.0).unwrap());
        assert!(vfnav_topo::line_of_sight(grid, from, *g), "a hidden goal {g:?} from {est:?}");
    }
    assert!(vfnav_floorplan::dist([end.x, end.y], goal) <= opts.planner.arrive_m + 1e-9, "ended at {end:?}");
    // Inside the corridor all along (the dummy robot drives through walls if told to).
    assert!(steps.iter().all(|s| s.0.x <= 20.0 && s.0.y <= 23.0 && (s.0.x >= 18.0 || s.0.y <= 2.0)));
    // Algorithm 1 alone: the door itself, far and hidden.
    let (steps, _) = nav_with(TopoPlanner::new(&map, opts.planner));
    assert_eq!(steps[0].1, [19.0, 20.0]);
    assert!(!vfnav_topo::line_of_sight(map.occupancy(), [start.x, start.y], steps[0].1));
}

/// On the final leg too: a goal in the start's own room, 25 m along the L-corridor round its
/// corner, is never handed over until it is near and in sight (the navigator hands the final
/// goal itself over only when the planner's goal is the final goal, not an intermediate one
/// towards it). With intermediate goals off it is the first goal.
#[test]
fn intermediate_goals_lead_to_a_final_goal_in_the_same_room() {
    let map = NavMap::new(&long_corridor()).unwrap();
    let opts = NavOptions::default();
    let start = Pose { x: 1.0, y: 1.0, yaw: 0.0 };
    let goal = [19.0, 12.0];
    assert_eq!(map.building().room_at([start.x, start.y]), map.building().room_at(goal), "one room");
    let nav_with = |waypoints: WaypointParams| {
        let log = Arc::new(Mutex::new(Log::default()));
        let modules = Modules {
            describer: None,
            pose: Box::new(TruePose),
            planner: Box::new(TopoPlanner::with_waypoints(&map, opts.planner, waypoints)),
            controller: Box::new(Steer { log: Arc::clone(&log) }),
        };
        let mut nav = Navigator::new(modules, goal, start, &opts);
        run(&mut nav, start, 600)
    };
    let (steps, end) = nav_with(opts.waypoints);
    let grid = map.occupancy();
    for (est, g, _) in &steps {
        let d = vfnav_floorplan::dist([est.x, est.y], *g);
        assert!(d <= opts.waypoints.max_goal_m + 1e-6, "a goal {d:.1} m away at {est:?}");
        let from = grid.center(grid.nearest_free([est.x, est.y], 1.0).unwrap());
        assert!(vfnav_topo::line_of_sight(grid, from, *g), "a hidden goal {g:?} from {est:?}");
    }
    assert!(vfnav_floorplan::dist([end.x, end.y], goal) <= opts.planner.arrive_m + 1e-9, "ended at {end:?}");
    assert!(steps.iter().all(|s| s.0.x <= 20.0 && (s.0.x >= 18.0 || s.0.y <= 2.0)), "inside the corridor");
    assert_eq!(steps.last().unwrap().1, goal, "the final goal itself at the end");
    // Without intermediate goals: the final goal itself, far and hidden, from the start.
    let (steps, _) = nav_with(WaypointParams { enabled: false, ..opts.waypoints });
    assert_eq!(steps[0].1, goal);
}

/// The path the intermediate goals are picked from keeps off the walls where the corridor allows
/// (`clearance_m`, `clearance_weight`): along the L-corridor every goal handed over lies at least
/// 0.14 m (nearly the 0.2 m margin) from the inflated plan grid's walls; with the weight 0 (the
/// shortest path) a goal lies one cell from the inflated edge.
#[test]
fn intermediate_goals_keep_off_the_walls() {
    let map = NavMap::new(&long_corridor()).unwrap();
    let start = Pose { x: 1.0, y: 1.0, yaw: 0.0 };
    let goal = [19.0, 22.0];
    let nearest_wall = |weight: f64| {
        let mut opts = NavOptions::default();
        opts.waypoints.clearance_weight = weight;
        let log = Arc::new(Mutex::new(Log::default()));
        let modules = Modules {
            describer: None,
            pose: Box::new(TruePose),
            planner: Box::new(TopoPlanner::with_waypoints(&map, opts.planner, opts.waypoints)),
            controller: Box::new(Steer { log: Arc::clone(&log) }),
        };
        let mut nav = Navigator::new(modules, goal, start, &opts);
        let (steps, end) = run(&mut nav, start, 600);
        assert!(
            vfnav_floorplan::dist([end.x, end.y], goal) <= opts.planner.arrive_m + 1e-9,
            "ended at {end:?}"
        );
        let grid = map.occupancy();
        steps.iter().map(|s| map.clearance()[grid.cell_of(s.1).unwrap()]).fold(f32::INFINITY, f32::min)
    };
    assert_eq!(NavOptions::default().waypoints.clearance_weight, 3.0, "on by default");
    let (kept, cut) = (nearest_wall(3.0), nearest_wall(0.0));
    assert!(kept >= 0.14, "a goal {kept} m from a wall (the shortest path: {cut})");
    assert!(cut <= 0.07, "the shortest path's goals {cut} m from a wall");
}

/// Four 3 × 3 m rooms round a loop: A (x 0–3, y 0–3), B (x 3–6, y 0–3), C (x 0–3, y 3–6) and D
/// (x 3–6, y 3–6); open doors A–B (0), B–D (1), A–C (2) and C–D (3).
fn ring() -> FloorPlan {
    plan(
        "ring",
        vec![
            wall([0.0, 0.0], [6.0, 0.0]),
            wall([6.0, 0.0], [6.0, 6.0]),
            wall([6.0, 6.0], [0.0, 6.0]),
            wall([0.0, 6.0], [0.0, 0.0]),
            wall([3.0, 0.0], [3.0, 6.0]),
            wall([0.0, 3.0], [6.0, 3.0]),
        ],
        vec![
            Door { a: [3.0, 1.1], b: [3.0, 1.9], open: true },
            Door { a: [4.1, 3.0], b: [4.9, 3.0], open: true },
            Door { a: [1.1, 3.0], b: [1.9, 3.0], open: true },
            Door { a: [3.0, 4.1], b: [3.0, 4.9], open: true },
        ],
    )
}

/// Whether the move a → b crosses the segment p → q.
fn crosses(a: Point, b: Point, p: Point, q: Point) -> bool {
    let side = |u: Point, v: Point, w: Point| (v[0] - u[0]) * (w[1] - u[1]) - (v[1] - u[1]) * (w[0] - u[0]);
    side(a, b, p) * side(a, b, q) <= 0.0 && side(p, q, a) * side(p, q, b) <= 0.0
}

/// As [`run`], in a world of the plan's walls with its doors `shut` closed: a forward move
/// through a wall or a shut door is blocked (the robot stays, the bumper reports it). Also
/// returns the last decision.
fn run_shut(
    nav: &mut Navigator<'_>,
    plan: &FloorPlan,
    shut: &[usize],
    start: Pose,
    max: usize,
) -> (Vec<(Pose, Point, Action)>, Pose, Option<vfnav_nav::Decision>) {
    let image = Image::new(8, 8);
    let (mut pose, mut odometry, mut collided) = (start, Odometry::default(), false);
    let (mut out, mut last) = (Vec::new(), None);
    for _ in 0..max {
        let obs =
            Observation { panorama: None, forward: Some(&image), odometry, collided, truth: Some(pose) };
        let d = nav.step(&obs).unwrap();
        out.push((d.estimate, d.goal, d.action));
        last = Some(d);
        if d.action == Action::Stop {
            break;
        }
        odometry = drive(d.action);
        let next = odometry.apply(pose);
        let (a, b) = ([pose.x, pose.y], [next.x, next.y]);
        let through_door =
            plan.doors.iter().enumerate().any(|(k, d)| !shut.contains(&k) && crosses(a, b, d.a, d.b));
        collided = !through_door && plan.walls.iter().any(|w| crosses(a, b, w.a, w.b));
        if collided {
            odometry = Odometry::default();
        } else {
            pose = next;
        }
    }
    (out, pose, last)
}

/// The true pose, Algorithm 1 with intermediate goals and the door check `doors`, and `controller`.
fn door_checked<'a>(
    map: &'a NavMap,
    opts: &NavOptions,
    doors: vfnav_nav::DoorCheckParams,
    controller: Box<dyn Controller + 'a>,
) -> Modules<'a> {
    Modules {
        describer: None,
        pose: Box::new(TruePose),
        planner: Box::new(
            TopoPlanner::with_waypoints(map, opts.planner, opts.waypoints).with_door_check(doors),
        ),
        controller,
    }
}

/// A door the plan says is open is shut: the robot is blocked at it, marks it shut and goes the
/// other way round the loop; with the other way shut too, it stops and reports that no way is
/// left instead of pressing on until the step limit. With the check off it stays at the door.
#[test]
fn a_door_found_shut_is_gone_round_or_reported() {
    let plan = ring();
    let map = NavMap::new(&plan).unwrap();
    let opts = NavOptions::default();
    assert!(opts.doors.enabled, "on by default");
    let (start, goal) = (Pose { x: 1.5, y: 1.5, yaw: 0.0 }, [4.5, 1.5]);
    let go = |shut: &[usize], doors: vfnav_nav::DoorCheckParams| {
        let modules =
            door_checked(&map, &opts, doors, Box::new(Steer { log: Arc::new(Mutex::new(Log::default())) }));
        let mut nav = Navigator::new(modules, goal, start, &opts);
        let (steps, end, last) = run_shut(&mut nav, &plan, shut, start, 400);
        (steps, end, last.unwrap(), nav.shut_doors())
    };
    // Door 0 shut: round by C and D into B, at the goal.
    let (steps, end, last, found) = go(&[0], opts.doors);
    assert_eq!(found, vec![0]);
    assert!(!last.plan.no_way && last.action == Action::Stop);
    assert!(vfnav_floorplan::dist([end.x, end.y], goal) <= opts.planner.arrive_m + 1e-9, "ended at {end:?}");
    assert!(steps.iter().any(|s| s.0.y > 3.5), "it went round through the rooms above");
    // Doors 0 and 2 shut: no way left, said so, well before the step limit.
    let (steps, end, last, found) = go(&[0, 2], opts.doors);
    assert_eq!(found, vec![0, 2]);
    assert!(last.plan.no_way && last.action == Action::Stop, "{last:?}");
    assert!(steps.len() < 200, "{} steps", steps.len());
    assert!(end.x < 3.0 && end.y < 3.0, "still in the start room: {end:?}");
    // Check off: pressing at door 0 until the step limit, never stopping.
    let off = vfnav_nav::DoorCheckParams { enabled: false, ..opts.doors };
    let (steps, _, last, found) = go(&[0], off);
    assert!(
        found.is_empty() && last.action != Action::Stop && steps.len() == 400,
        "{} {last:?} {:?}",
        steps.len(),
        &steps[steps.len().saturating_sub(5)..]
    );
}

/// Room A wraps round room B (x 3–6, y 3–6) on the west and the south; door 0 (x 3, y 4.1–4.9)
/// and door 1 (y 3, x 4.6–5.4) both join them.
fn wrapped() -> FloorPlan {
    plan(
        "wrapped",
        vec![
            wall([0.0, 0.0], [6.0, 0.0]),
            wall([6.0, 0.0], [6.0, 6.0]),
            wall([6.0, 6.0], [0.0, 6.0]),
            wall([0.0, 6.0], [0.0, 0.0]),
            wall([3.0, 3.0], [3.0, 6.0]),
            wall([3.0, 3.0], [6.0, 3.0]),
        ],
        vec![
            Door { a: [3.0, 4.1], b: [3.0, 4.9], open: true },
            Door { a: [4.6, 3.0], b: [5.4, 3.0], open: true },
        ],
    )
}

/// Once a door is found shut, no goal handed to the controller lies across it: from the west of
/// A the plan's straight line to door 1 runs through door 0 and B (the plan draws door 0 open),
/// and a controller that drove it would press into door 0 until the step limit. The goals lead
/// round A's corner instead, and the robot arrives.
#[test]
fn goals_never_lead_through_a_door_found_shut() {
    let plan = wrapped();
    let map = NavMap::new(&plan).unwrap();
    let opts = NavOptions::default();
    let (start, goal) = (Pose { x: 1.5, y: 4.5, yaw: 0.0 }, [4.5, 4.5]);
    let modules =
        door_checked(&map, &opts, opts.doors, Box::new(Steer { log: Arc::new(Mutex::new(Log::default())) }));
    let mut nav = Navigator::new(modules, goal, start, &opts);
    let (steps, end, last) = run_shut(&mut nav, &plan, &[0], start, 600);
    assert_eq!(nav.shut_doors(), vec![0]);
    assert!(steps.iter().any(|s| s.0.x > 2.0 && s.0.y < 3.0), "it went south round B");
    // The goals are door 0 (or the point past it) until it is found shut, then others.
    let door = &plan.doors[0];
    let found = steps.iter().position(|s| vfnav_floorplan::dist(s.1, [3.0, 4.5]) > 1.0).unwrap();
    assert!(steps[..found].iter().all(|s| s.0.x < 3.0), "it never got through door 0");
    for (k, s) in steps.iter().enumerate().skip(found) {
        assert!(!crosses([s.0.x, s.0.y], s.1, door.a, door.b), "step {k}: goal {:?} from {:?}", s.1, s.0);
    }
    let last = last.unwrap();
    assert!(!last.plan.no_way && last.action == Action::Stop, "{last:?}");
    assert!(vfnav_floorplan::dist([end.x, end.y], goal) <= opts.planner.arrive_m + 1e-9, "ended at {end:?}");
}

/// With `retry_pressed`, doors found shut by pressing alone are tried once more before no way is
/// reported: both ways round the ring shut, the robot presses one of them again (more steps, a
/// second visit to a door) and then reports, still well before the step limit.
#[test]
fn doors_found_by_pressing_are_tried_again_before_no_way_with_retry_pressed() {
    let plan = ring();
    let map = NavMap::new(&plan).unwrap();
    let opts = NavOptions::default();
    let (start, goal) = (Pose { x: 1.5, y: 1.5, yaw: 0.0 }, [4.5, 1.5]);
    let go = |doors: vfnav_nav::DoorCheckParams| {
        let modules =
            door_checked(&map, &opts, doors, Box::new(Steer { log: Arc::new(Mutex::new(Log::default())) }));
        let mut nav = Navigator::new(modules, goal, start, &opts);
        let (steps, _, last) = run_shut(&mut nav, &plan, &[0, 2], start, 600);
        (steps, last.unwrap(), nav.shut_doors())
    };
    // The ring's doors are 0.8 m wide: with the default `jamb_m` (0.3) the mouth is 0.2 m
    // across and the dummy robot's presses fall outside it (the doors are found by staying);
    // at 0.2 they count.
    let pressing = vfnav_nav::DoorCheckParams { jamb_m: 0.2, ..opts.doors };
    let (once, last, found) = go(pressing);
    assert!(last.plan.no_way && found.len() == 2);
    let retry = vfnav_nav::DoorCheckParams { retry_pressed: true, ..pressing };
    let (twice, last, found) = go(retry);
    assert!(last.plan.no_way && last.action == Action::Stop, "{last:?}");
    assert_eq!(found.len(), 2, "{found:?}");
    assert!(twice.len() > once.len() && twice.len() < 400, "{} then {} steps", once.len(), twice.len());
    // The robot went back to a door it had found shut: it came within 0.6 m of door 0's or door
    // 2's centre again after first leaving it.
    let visits = |c: Point| {
        let near: Vec<bool> = twice.iter().map(|s| vfnav_floorplan::dist([s.0.x, s.0.y], c) < 0.6).collect();
        near.windows(2).filter(|w| !w[0] && w[1]).count()
    };
    assert!(visits([3.0, 1.5]) + visits([1.5, 3.0]) >= 3, "{} {}", visits([3.0, 1.5]), visits([1.5, 3.0]));
}

/// The true pose, but within 0.4 m of door 0's centre (x 3, y 1.5) the estimate is put 0.9 m
/// on, through the door: an estimate that slid through a shut leaf into the next room.
struct SlidThrough;

impl vfnav_nav::PoseSource for SlidThrough {
    fn needs_descriptor(&self) -> bool {
        false
    }

    fn needs_first_fix(&self) -> bool {
        false
    }

    fn update(
        &mut self,
        input: &vfnav_nav::PoseInput<'_>,
        _: &mut vfnav_nav::StepTimes,
    ) -> Result<Option<Pose>, ModuleError> {
        let t = input.truth.ok_or("needs the truth")?;
        let at_door = vfnav_floorplan::dist([t.x, t.y], [3.0, 1.5]) < 0.4;
        Ok(Some(if at_door { Pose { x: t.x + 0.9, ..t } } else { t }))
    }
}

/// With `arrive_drift_m`, an arrival the robot's own motion does not bear out is doubted: door 0
/// is shut and the estimate jumps through it to the goal just behind it while the robot stands
/// at the leaf. Without the check the robot stops there, in the wrong room; with it door 0
/// counts as shut, the plan goes round by C and D, and the robot truly arrives.
#[test]
fn an_arrival_the_odometry_does_not_bear_out_marks_the_door_it_slid_through() {
    let plan = ring();
    let map = NavMap::new(&plan).unwrap();
    let opts = NavOptions::default();
    let (start, goal) = (Pose { x: 1.5, y: 1.5, yaw: 0.0 }, [3.8, 1.5]);
    let go = |doors: vfnav_nav::DoorCheckParams| {
        let modules = Modules {
            describer: None,
            pose: Box::new(SlidThrough),
            planner: Box::new(
                TopoPlanner::with_waypoints(&map, opts.planner, opts.waypoints).with_door_check(doors),
            ),
            controller: Box::new(Steer { log: Arc::new(Mutex::new(Log::default())) }),
        };
        let mut nav = Navigator::new(modules, goal, start, &opts);
        let (_, end, last) = run_shut(&mut nav, &plan, &[0], start, 600);
        (end, last.unwrap(), nav.shut_doors())
    };
    let (end, last, found) = go(opts.doors);
    assert!(last.action == Action::Stop && !last.plan.no_way && found.is_empty(), "{last:?} {found:?}");
    assert!(end.x < 3.0, "stopped in the start room, behind the door: {end:?}");
    let check = vfnav_nav::DoorCheckParams { arrive_drift_m: 0.5, ..opts.doors };
    let (end, last, found) = go(check);
    assert_eq!(found, vec![0]);
    assert!(last.action == Action::Stop && !last.plan.no_way, "{last:?}");
    assert!(vfnav_floorplan::dist([end.x, end.y], goal) <= opts.planner.arrive_m + 1e-9, "ended at {end:?}");
}

/// Steers as [`Steer`] does, but on its `hesitate_on`-th task (counted by resets) it will not
/// come within 1.3 m of the goal: it turns in place there, as the policy does when it sees a
/// shut leaf and stays in the room.
struct Hesitant {
    tasks: usize,
    hesitate_on: usize,
}

impl Controller for Hesitant {
    fn reset(&mut self) {
        self.tasks += 1;
    }

    fn act(&mut self, input: &ControlInput<'_>) -> Result<Action, ModuleError> {
        let g = input.goal;
        Ok(if self.tasks == self.hesitate_on && g.rho_m < 1.3 {
            Action::Left
        } else {
            steer(g.rho_m, g.phi_rad)
        })
    }
}

/// A robot waiting at a shut door without pressing into it is near the door it came in by as
/// well; that open door is not the one marked shut. Ring: A → B by door 0, then door 1 (B → D)
/// is shut and the robot stays in B short of it; door 1 is found shut and the robot goes round
/// by A, C and D to the goal.
#[test]
fn staying_at_a_shut_door_marks_that_door_not_the_one_behind() {
    let plan = ring();
    let map = NavMap::new(&plan).unwrap();
    let opts = NavOptions::default();
    let (start, goal) = (Pose { x: 1.5, y: 1.5, yaw: 0.0 }, [5.2, 4.0]);
    let tasks = |hesitate_on: usize| {
        let modules = door_checked(&map, &opts, opts.doors, Box::new(Hesitant { tasks: 0, hesitate_on }));
        let mut nav = Navigator::new(modules, goal, start, &opts);
        let (steps, end, last) = run_shut(&mut nav, &plan, &[1], start, 600);
        (steps, end, last.unwrap(), nav.shut_doors())
    };
    // Hesitating on the task after door 0 (the first task is door 0 itself).
    let (steps, end, last, found) = tasks(2);
    assert_eq!(found, vec![1], "{} steps", steps.len());
    assert!(!last.plan.no_way && last.action == Action::Stop, "{last:?}");
    assert!(vfnav_floorplan::dist([end.x, end.y], goal) <= opts.planner.arrive_m + 1e-9, "ended at {end:?}");
    assert!(steps.iter().any(|s| s.0.y > 3.0 && s.0.x < 3.0), "it went round through C");
}

/// Rooms A and B below C, one wide door over the partition between A and B
/// (`fixtures/plans/tests/wide-door.json`).
fn wide_door_over_two_rooms() -> FloorPlan {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/plans/tests/wide-door.json");
    FloorPlan::read(&path).unwrap()
}

/// Steers as [`Steer`] does but never comes within 1.3 m of a goal: it turns in place there.
struct Timid;

impl Controller for Timid {
    fn reset(&mut self) {}

    fn act(&mut self, input: &ControlInput<'_>) -> Result<Action, ModuleError> {
        let g = input.goal;
        Ok(if g.rho_m < 1.3 { Action::Left } else { steer(g.rho_m, g.phi_rad) })
    }
}

/// A door that joins three rooms is two edges of the graph; its evidence counts once a step.
/// The robot waits short of the wide door (it never comes within 1.3 m): the door is marked
/// shut after `stall_steps` steps near it, tried once more, and after as many again the robot
/// reports that no way is left.
#[test]
fn a_stay_at_a_door_of_three_rooms_counts_once_a_step() {
    let plan = wide_door_over_two_rooms();
    let map = NavMap::new(&plan).unwrap();
    assert_eq!(map.topo().door_rooms(0).len(), 3, "the door joins A, B and C");
    assert_eq!(map.topo().doors().count(), 2, "A and B each to C");
    assert_eq!(map.topo().door_ids(), vec![0]);
    let opts = NavOptions::default();
    let (start, goal) = (Pose { x: 1.0, y: 1.0, yaw: 0.0 }, [1.5, 5.0]);
    let modules = door_checked(&map, &opts, opts.doors, Box::new(Timid));
    let mut nav = Navigator::new(modules, goal, start, &opts);
    let (steps, _, last) = run_shut(&mut nav, &plan, &[], start, 600);
    let last = last.unwrap();
    assert!(last.plan.no_way && last.action == Action::Stop, "{last:?}");
    assert_eq!(nav.shut_doors(), vec![0]);
    let door = [3.0, 3.0];
    let near =
        steps.iter().filter(|s| vfnav_floorplan::dist([s.0.x, s.0.y], door) <= opts.doors.near_m).count();
    let stall = opts.doors.stall_steps as usize;
    assert!((2 * stall..2 * stall + 5).contains(&near), "{near} steps near the door, {} in all", steps.len());
}

/// The true pose, but untrusted on the steps `lost` (as a localizer that lost track and is
/// finding the pose again, one restart counted from then), and `wrong_at` instead on the steps
/// `wrong` (trusted or not); `first_fix`: whether it needs a fix before the first move.
struct Scripted {
    step: usize,
    lost: std::ops::Range<usize>,
    wrong: std::ops::Range<usize>,
    wrong_at: [f64; 2],
    first_fix: bool,
}

impl vfnav_nav::PoseSource for Scripted {
    fn needs_descriptor(&self) -> bool {
        false
    }
    fn needs_first_fix(&self) -> bool {
        self.first_fix
    }
    fn update(
        &mut self,
        input: &vfnav_nav::PoseInput<'_>,
        _: &mut vfnav_nav::StepTimes,
    ) -> Result<Option<Pose>, ModuleError> {
        self.step += 1;
        let t = input.truth.ok_or("needs the truth")?;
        let [x, y] = self.wrong_at;
        Ok(Some(if self.wrong.contains(&self.step) { Pose { x, y, ..t } } else { t }))
    }
    fn trusted(&self) -> bool {
        !self.lost.contains(&self.step)
    }
    fn restarts(&self) -> u32 {
        u32::from(!self.lost.is_empty() && self.step >= self.lost.start)
    }
}

#[test]
fn an_untrusted_pose_is_not_planned_on_and_the_plan_restarts_when_trust_returns() {
    let map = NavMap::new(&two_rooms()).unwrap();
    let log = Arc::new(Mutex::new(Log::default()));
    let opts = NavOptions::default();
    let modules = Modules {
        describer: None,
        pose: Box::new(Scripted {
            step: 0,
            lost: 5..12,
            wrong: 5..12,
            wrong_at: [7.5, 0.5],
            first_fix: false,
        }),
        planner: Box::new(TopoPlanner::new(&map, opts.planner)),
        controller: Box::new(Steer { log: Arc::clone(&log) }),
    };
    let start = Pose { x: 1.0, y: 1.5, yaw: 0.0 };
    let goal = [7.0, 2.0];
    let mut nav = Navigator::new(modules, goal, start, &opts);
    let (steps, end) = run(&mut nav, start, 300);
    // While untrusted (decisions 5..12 follow the untrusted updates 5..12), the goal is a point
    // straight ahead of the estimate, not the door or the goal.
    for (est, g, a) in &steps[5..11] {
        let ahead = [
            est.x + vfnav_nav::EXPLORE_AHEAD_M * est.yaw.cos(),
            est.y + vfnav_nav::EXPLORE_AHEAD_M * est.yaw.sin(),
        ];
        assert!(vfnav_floorplan::dist(*g, ahead) < 1e-9, "{g:?} {ahead:?}");
        assert_ne!(*a, Action::Stop, "no stop on an untrusted pose");
    }
    // Trusted again, it plans afresh and arrives.
    assert_eq!(steps.last().unwrap().2, Action::Stop);
    assert!(vfnav_floorplan::dist([end.x, end.y], goal) <= opts.planner.arrive_m + 1e-9, "{end:?}");
    assert_eq!(nav.restarts(), 1);
    assert!(nav.trusted());
}

/// The true pose, whose check before the final stop fails the first time.
struct Doubtful {
    verified: u32,
}

impl vfnav_nav::PoseSource for Doubtful {
    fn needs_descriptor(&self) -> bool {
        false
    }
    fn needs_first_fix(&self) -> bool {
        false
    }
    fn update(
        &mut self,
        input: &vfnav_nav::PoseInput<'_>,
        _: &mut vfnav_nav::StepTimes,
    ) -> Result<Option<Pose>, ModuleError> {
        Ok(Some(input.truth.ok_or("needs the truth")?))
    }
    fn verify(&mut self) -> Result<bool, ModuleError> {
        self.verified += 1;
        Ok(self.verified > 1)
    }
}

#[test]
fn the_robot_does_not_stop_on_a_pose_its_last_check_is_against() {
    let map = NavMap::new(&two_rooms()).unwrap();
    let log = Arc::new(Mutex::new(Log::default()));
    let opts = NavOptions::default();
    let modules = Modules {
        describer: None,
        pose: Box::new(Doubtful { verified: 0 }),
        planner: Box::new(TopoPlanner::new(&map, opts.planner)),
        controller: Box::new(Steer { log: Arc::clone(&log) }),
    };
    let start = Pose { x: 1.0, y: 1.5, yaw: 0.0 };
    let goal = [7.0, 2.0];
    let mut nav = Navigator::new(modules, goal, start, &opts);
    let (steps, end) = run(&mut nav, start, 300);
    // The first stop was refused (the step before the final one moved on), the second taken.
    let first_arrival = steps
        .iter()
        .position(|(e, _, _)| vfnav_floorplan::dist([e.x, e.y], goal) <= opts.planner.arrive_m)
        .unwrap();
    assert_ne!(steps[first_arrival].2, Action::Stop, "the doubted stop is not taken");
    assert_eq!(steps.last().unwrap().2, Action::Stop);
    assert!(vfnav_floorplan::dist([end.x, end.y], goal) <= 0.5, "{end:?}");
}

/// A position code as a descriptor (the same in every direction): smooth, different at every
/// place of the two rooms.
fn code(p: Point) -> Vec<f32> {
    let one = [(p[0] * 0.6).cos(), (p[0] * 0.6).sin(), (p[1] * 0.9).cos(), (p[1] * 0.9).sin(), 0.3];
    (0..8).flat_map(|_| one.iter().map(|&v| v as f32)).collect()
}

/// Map descriptors of `cells` of `map`'s grid, each from `code_of` at the cell's centre.
fn coded_descriptors(
    map: &NavMap,
    cells: Vec<u32>,
    code_of: fn(Point) -> Vec<f32>,
) -> vfnav_descriptor::MapDescriptors {
    let spec = *map.building().spec();
    let data: Vec<f32> = cells
        .iter()
        .flat_map(|&c| {
            let (i, j) = spec.cell(c as usize);
            code_of(spec.center(i, j))
        })
        .collect();
    // 8 segments of a code's length / 8 values each.
    let d = code_of([0.0, 0.0]).len() / 8;
    vfnav_descriptor::MapDescriptors::new(&spec, 8, d, cells, data).unwrap()
}

/// The two rooms with map descriptors from [`code`].
fn coded_map() -> NavMap {
    let map = NavMap::new(&two_rooms()).unwrap();
    let md = coded_descriptors(&map, vfnav_descriptor::sample_cells(map.building()), code);
    map.with_descriptors(md)
}

/// Steps `loc` `n` times standing still, seeing the view of `at`; the trust after each step.
fn watch(loc: &mut MapLocalizer<'_>, at: Point, n: usize) -> Vec<bool> {
    use vfnav_nav::PoseSource;
    let desc = vfnav_descriptor::Descriptor { v: 8, d: 5, data: code(at) };
    let mut times = vfnav_nav::StepTimes::default();
    (0..n)
        .map(|_| {
            let input =
                vfnav_nav::PoseInput { odometry: Odometry::default(), descriptor: Some(&desc), truth: None };
            loc.update(&input, &mut times).unwrap();
            loc.trusted()
        })
        .collect()
}

/// Tracking from a known start reads only the score window around the activity: it never builds
/// the peak index of the global search (on a 5,173 m² floor that took 4.9 s in the first step,
/// 10 ms a step over a 500-step episode); matching does.
#[test]
fn tracking_from_a_known_start_does_not_build_the_global_search_index() {
    let start = Pose { x: 1.5, y: 1.5, yaw: 0.0 };
    let map = coded_map();
    let mut loc = MapLocalizer::new(&map, &LocalizerParams::default(), Init::Known, start).unwrap();
    watch(&mut loc, [1.5, 1.5], 20);
    assert!(!map.peak_built(), "the tracking step built the peak index");
    let map = coded_map();
    let matching = LocalizerParams { mode: Mode::Matching, ..LocalizerParams::default() };
    let mut loc = MapLocalizer::new(&map, &matching, Init::Known, start).unwrap();
    watch(&mut loc, [1.5, 1.5], 2);
    assert!(map.peak_built(), "matching reads the peak index");
}

#[test]
fn a_kidnapped_localizer_notices_restarts_and_finds_the_pose() {
    use vfnav_nav::PoseSource;
    let map = coded_map();
    let start = Pose { x: 1.5, y: 1.5, yaw: 0.0 };
    // After a known start relocalization is off unless asked for (a kidnap is the reason).
    let mut plain = MapLocalizer::new(&map, &LocalizerParams::default(), Init::Known, start)
        .unwrap()
        .with_relocalization(vfnav_nav::RelocParams::default());
    assert!(watch(&mut plain, [6.5, 1.5], 40).iter().all(|&t| t));
    assert_eq!(plain.restarts(), 0);
    let always = vfnav_nav::RelocParams { after_known_start: true, ..vfnav_nav::RelocParams::default() };
    // Seeing where it is: no restart, trusted throughout.
    let mut loc = MapLocalizer::new(&map, &LocalizerParams::default(), Init::Known, start)
        .unwrap()
        .with_relocalization(always);
    assert!(watch(&mut loc, [1.5, 1.5], 60).iter().all(|&t| t));
    assert_eq!(loc.restarts(), 0);
    // Carried to the other room: it notices, restarts and finds the new place.
    let trust = watch(&mut loc, [6.5, 1.5], 80);
    assert!(loc.restarts() >= 1, "noticed");
    assert!(trust.iter().any(|&t| !t), "not trusted while finding the pose");
    assert!(*trust.last().unwrap(), "trusted again");
    let e = loc.localizer().estimate();
    assert!((e.x - 6.5).hypot(e.y - 1.5) < 1.0, "found: {e:?}");
    // Switched off, it stays on the old place and trusts it.
    let off = vfnav_nav::RelocParams { enabled: false, ..always };
    let mut blind = MapLocalizer::new(&map, &LocalizerParams::default(), Init::Known, start)
        .unwrap()
        .with_relocalization(off);
    assert!(watch(&mut blind, [6.5, 1.5], 80).iter().all(|&t| t));
    assert_eq!(blind.restarts(), 0);
    // An unknown start is not trusted until the checks agree, then it is, at the right place.
    let mut global = MapLocalizer::new(&map, &LocalizerParams::default(), Init::Global, start).unwrap();
    let trust = watch(&mut global, [2.5, 2.0], 40);
    assert!(!trust[0] && *trust.last().unwrap(), "{trust:?}");
    let e = global.localizer().estimate();
    assert!((e.x - 2.5).hypot(e.y - 2.0) < 1.0, "found: {e:?}");
    assert!(global.searched() && loc.searched() && !blind.searched(), "found by a search, or tracked");
}

/// After a known start the checks come every `check_every_known_start` steps (a robot that may
/// be carried away), not every `check_every` (after an unknown start): carried to the other room,
/// the networks restart at the third check against the estimate.
#[test]
fn a_known_start_checks_at_its_own_interval() {
    let map = coded_map();
    let start = Pose { x: 1.5, y: 1.5, yaw: 0.0 };
    for every in [2u32, 3, 5] {
        let reloc = vfnav_nav::RelocParams {
            after_known_start: true,
            check_every: 7,
            check_every_known_start: every,
            ..vfnav_nav::RelocParams::default()
        };
        let mut loc = MapLocalizer::new(&map, &LocalizerParams::default(), Init::Known, start)
            .unwrap()
            .with_relocalization(reloc);
        assert!(watch(&mut loc, [1.5, 1.5], 10 * every as usize).iter().all(|&t| t));
        let trust = watch(&mut loc, [6.5, 1.5], 40);
        let restarted = trust.iter().position(|&t| !t).expect("noticed") as u32 + 1;
        assert!(
            2 * every < restarted && restarted <= 3 * every,
            "every {every}: restarted after {restarted} steps"
        );
    }
}

#[test]
fn a_trusted_estimate_the_goal_cannot_be_reached_from_is_explored_from_not_an_error() {
    // The two rooms and a closed room beside them (no door).
    let mut plan = two_rooms();
    plan.walls.push(wall([8.0, 0.0], [10.0, 0.0]));
    plan.walls.push(wall([10.0, 0.0], [10.0, 3.0]));
    plan.walls.push(wall([10.0, 3.0], [8.0, 3.0]));
    let map = NavMap::new(&plan).unwrap();
    let log = Arc::new(Mutex::new(Log::default()));
    let opts = NavOptions::default();
    let start = Pose { x: 1.0, y: 1.5, yaw: 0.0 };
    let goal = [7.0, 2.0];
    // Trusted again in the closed room; and a first fix there (a wrong fix after an unknown start).
    for (lost, wrong, first_fix) in [(3..6, 6..12, false), (0..0, 0..8, true)] {
        let modules = Modules {
            describer: None,
            pose: Box::new(Scripted { step: 0, lost, wrong, wrong_at: [9.0, 1.5], first_fix }),
            planner: Box::new(TopoPlanner::new(&map, opts.planner)),
            controller: Box::new(Steer { log: Arc::clone(&log) }),
        };
        let mut nav = Navigator::new(modules, goal, start, &opts);
        let (steps, end) = run(&mut nav, start, 300);
        assert_eq!(steps.last().unwrap().2, Action::Stop);
        assert!(vfnav_floorplan::dist([end.x, end.y], goal) <= opts.planner.arrive_m + 1e-9, "{end:?}");
    }
}

/// Steers as [`Steer`] does for its first `calls` calls, then turns in place for good.
struct Freezes {
    calls: usize,
}

impl Controller for Freezes {
    fn reset(&mut self) {}

    fn act(&mut self, input: &ControlInput<'_>) -> Result<Action, ModuleError> {
        if self.calls == 0 {
            return Ok(Action::Left);
        }
        self.calls -= 1;
        let g = input.goal;
        Ok(steer(g.rho_m, g.phi_rad))
    }
}

/// A robot that has come through the only door into the goal's room and lingers there within
/// 2 m of that door, short of the goal, has not found the door shut: it is through it (an office
/// floor episode once ended 1.9 m from its goal with "no way left").
#[test]
fn lingering_in_the_goal_room_near_the_door_behind_is_not_a_shut_door() {
    let plan = two_rooms();
    let map = NavMap::new(&plan).unwrap();
    let opts = NavOptions::default();
    // The watchdog would drive it on; here it stays where it froze.
    let mut opts = opts;
    opts.unstick.enabled = false;
    let (start, goal) = (Pose { x: 1.5, y: 1.5, yaw: 0.0 }, [6.5, 1.5]);
    let modules = door_checked(&map, &opts, opts.doors, Box::new(Freezes { calls: 14 }));
    let mut nav = Navigator::new(modules, goal, start, &opts);
    let (steps, end, last) = run_shut(&mut nav, &plan, &[], start, 400);
    let last = last.unwrap();
    assert!(end.x > 4.3 && vfnav_floorplan::dist([end.x, end.y], [4.0, 1.5]) < 2.0, "froze at {end:?}");
    assert_eq!(steps.len(), 400);
    assert!(!last.plan.no_way && nav.shut_doors().is_empty(), "{last:?}, shut {:?}", nav.shut_doors());
}

#[test]
fn a_line_through_a_wall_is_out_of_sight_and_one_through_the_doorway_is_not() {
    let map = NavMap::new(&two_rooms()).unwrap();
    assert!(map.in_sight([1.0, 1.5], [3.0, 2.5]), "within a room");
    assert!(map.in_sight([3.5, 1.5], [4.5, 1.5]), "through the open door");
    assert!(!map.in_sight([3.5, 0.5], [4.5, 0.5]), "through the wall beside the door");
    assert!(!map.in_sight([1.0, 1.5], [1.0, 5.0]), "out through the outer wall");
    assert!(!map.in_sight([1.0, 1.5], [30.0, 1.5]), "off the grid");
}

/// Carried 1.2 m, through the wall beside the door into the other room: closer than `far_m`, so
/// without `walls` no check is against the estimate and it stays where it was; with them the
/// best cell behind the wall counts as far, the networks restart and find the new place.
#[test]
fn a_robot_carried_through_a_wall_into_the_next_room_is_noticed() {
    use vfnav_nav::PoseSource;
    let map = coded_map();
    let start = Pose { x: 3.4, y: 0.5, yaw: 0.0 };
    let always = vfnav_nav::RelocParams { after_known_start: true, ..vfnav_nav::RelocParams::default() };
    for walls in [false, true] {
        let reloc = vfnav_nav::RelocParams { walls, ..always };
        let mut loc = MapLocalizer::new(&map, &LocalizerParams::default(), Init::Known, start)
            .unwrap()
            .with_relocalization(reloc);
        assert!(watch(&mut loc, [3.4, 0.5], 30).iter().all(|&t| t));
        assert!(!loc.searched(), "tracked from the known start");
        let trust = watch(&mut loc, [4.6, 0.5], 80);
        let e = loc.localizer().estimate();
        assert_eq!(loc.searched(), loc.restarts() > 0, "found again by a search after a restart");
        if walls {
            assert!(loc.restarts() >= 1, "noticed");
            assert!(*trust.last().unwrap(), "trusted again");
            assert!((e.x - 4.6).hypot(e.y - 0.5) < 0.5, "found: {e:?}");
        } else {
            assert_eq!(loc.restarts(), 0, "a best cell 1.2 m away never counts without walls");
            assert!(trust.iter().all(|&t| t));
        }
    }
}

/// What the robot sees where door `door` of [`coded_map`]'s plan is shut: another code than the
/// plan's at the same place (as the map branch gives another descriptor with the door closed).
fn leaf_code(p: Point) -> Vec<f32> {
    code([p[0] + 2.5, p[1] - 1.7])
}

/// A closed-door view of `map`'s door: [`leaf_code`] at the door's view cells.
fn leaf_view(map: &NavMap) -> vfnav_descriptor::MapDescriptors {
    coded_descriptors(map, map.door_view_cells(0), leaf_code)
}

/// [`coded_map`] with the closed-door view of its door ([`leaf_view`]).
fn coded_map_with_leaf() -> NavMap {
    let map = coded_map();
    let view = leaf_view(&map);
    map.with_door_views(vec![(0, view)])
}

#[test]
fn a_door_view_samples_both_sides_of_the_door_near_it_and_not_its_line() {
    let map = coded_map();
    let spec = *map.building().spec();
    let cells = map.door_view_cells(0);
    assert!(cells.windows(2).all(|w| w[0] < w[1]), "sorted");
    let pts: Vec<Point> = cells
        .iter()
        .map(|&c| {
            let (i, j) = spec.cell(c as usize);
            assert!(i % vfnav_nav::DOOR_VIEW_STRIDE == 0 && j % vfnav_nav::DOOR_VIEW_STRIDE == 0);
            spec.center(i, j)
        })
        .collect();
    assert!(pts.iter().all(|p| vfnav_floorplan::dist(*p, [4.0, 1.5]) <= vfnav_nav::DOOR_VIEW_RADIUS_M));
    assert!(pts.iter().all(|p| (p[0] - 4.0).abs() >= vfnav_nav::DOOR_VIEW_GAP_M), "none on the door line");
    assert!(pts.iter().any(|p| p[0] < 3.5) && pts.iter().any(|p| p[0] > 4.5), "both rooms");
    assert!(map.door_view_cells(7).is_empty(), "no such door");
}

/// The panorama fits the closed-door view better where the door is shut, the plan better where
/// it is open; a rival door whose closed view fits as well takes the evidence away.
#[test]
fn a_shut_leaf_fits_the_closed_door_view_and_an_open_door_the_plan() {
    let map = coded_map_with_leaf();
    let at = [3.3, 1.5];
    let shut = vfnav_descriptor::Descriptor { v: 8, d: 5, data: leaf_code(at) };
    let open = vfnav_descriptor::Descriptor { v: 8, d: 5, data: code(at) };
    let s = map.door_looks_shut(0, &shut, at).unwrap().unwrap();
    let o = map.door_looks_shut(0, &open, at).unwrap().unwrap();
    assert!(s.margin() > 0.05 && o.margin() < -0.05, "shut {s:?}, open {o:?}");
    assert!(s.closed > 0.99, "the leaf's own view fits exactly: {s:?}");
    // Out of the view's reach, or a door without a view: no reading.
    assert!(map.door_looks_shut(0, &shut, [1.0, 1.5]).unwrap().is_none());
    assert!(coded_map().door_looks_shut(0, &shut, at).unwrap().is_none());
    // Another door's closed view that explains the panorama as well: not this door.
    let both = coded_map().with_door_views(vec![(0, leaf_view(&map)), (1, leaf_view(&map))]);
    assert!(both.door_looks_shut(0, &shut, at).unwrap().unwrap().margin() <= 0.0);
}

/// The plan's best fit near a point reads every map point within the radius and none beyond it.
#[test]
fn the_plans_fit_near_an_estimate_reads_the_points_within_the_radius() {
    let map = coded_map();
    let at = [3.0, 1.5];
    let there = vfnav_descriptor::Descriptor { v: 8, d: 5, data: code([4.6, 1.5]) };
    let wide = map.plan_fit_near(&there, at, 2.0).unwrap().unwrap();
    let narrow = map.plan_fit_near(&there, at, 0.5).unwrap().unwrap();
    assert!(wide > 0.99, "the place 1.6 m away is within 2 m: {wide}");
    assert!(narrow < wide - 0.02, "but not within 0.5 m: {narrow} against {wide}");
    let own = vfnav_descriptor::Descriptor { v: 8, d: 5, data: code(at) };
    assert!(map.plan_fit_near(&own, at, 0.1).unwrap().unwrap() > 0.99);
    assert!(map.plan_fit_near(&own, [40.0, 40.0], 1.0).unwrap().is_none(), "no point within reach");
    assert!(NavMap::new(&two_rooms()).unwrap().plan_fit_near(&own, at, 2.0).unwrap().is_none());
}

/// A closed-door view that looks like the plan 1.2 m further on: what a robot sees whose estimate
/// is 1.2 m short of where it stands, unnoticed, when the plan with a nearby door closed happens to
/// fit better at the estimate than the plan itself.
fn mimic_code(p: Point) -> Vec<f32> {
    code([p[0] + 1.2, p[1]])
}

/// With `seen_near_m` the sight check holds out against the error of an estimate found by a
/// search: a panorama the plan explains within that radius of the estimate marks nothing, a leaf no
/// place of the plan explains is still seen; an estimate tracked from a known start is read without
/// the allowance.
#[test]
fn the_sight_check_allows_for_an_estimate_off_by_up_to_seen_near_m() {
    use vfnav_nav::{Feedback, GoalPlanner};
    let base = coded_map();
    let mimic = coded_descriptors(&base, base.door_view_cells(0), mimic_code);
    let leafy = coded_map_with_leaf();
    let mimicking = coded_map().with_door_views(vec![(0, mimic)]);
    let opts = NavOptions::default();
    let at = Pose { x: 3.0, y: 1.5, yaw: 0.0 };
    let reported = |map: &NavMap, near_m: f64, searched: bool, view: Vec<f32>| {
        let doors = vfnav_nav::DoorCheckParams { seen_near_m: near_m, ..opts.doors };
        let mut p = TopoPlanner::with_waypoints(map, opts.planner, opts.waypoints).with_door_check(doors);
        p.start(Pose { x: 1.5, y: 1.5, yaw: 0.0 }, [6.5, 1.5]).unwrap();
        let desc = vfnav_descriptor::Descriptor { v: 8, d: 5, data: view };
        let turn = Feedback { action: Action::Left, ..Feedback::default() };
        (0..30).any(|_| {
            p.see(&desc, searched);
            p.update(at, turn).unwrap().no_way
        })
    };
    let off_by = mimic_code([at.x, at.y]);
    assert!(
        reported(&mimicking, 0.0, true, off_by.clone()),
        "without the allowance the mimic is taken for a leaf"
    );
    assert!(!reported(&mimicking, 2.0, true, off_by.clone()), "the plan 1.2 m on explains it");
    assert!(
        reported(&mimicking, 2.0, false, off_by),
        "an estimate tracked from a known start is read as it is"
    );
    assert!(reported(&leafy, 2.0, true, leaf_code([at.x, at.y])), "a leaf nothing near explains is seen");
}

/// A robot pressing 0.35 m inside the end of the only door (0.8 m wide) facing through it: a
/// press in the door's mouth with the estimate tracked from a known start (the door is found
/// shut, no way left), not with one found by a search, whose jambs count `jamb_searched_m`
/// wider (0.45 m: this door then has no mouth at all), unless that allowance is 0.
#[test]
fn a_searched_estimate_reads_presses_with_wider_jambs() {
    use vfnav_nav::{Feedback, GoalPlanner};
    let map = coded_map();
    let opts = NavOptions::default();
    assert!(opts.doors.jamb_searched_m > 0.0);
    let at = Pose { x: 3.8, y: 1.45, yaw: 0.0 };
    let reported = |doors: vfnav_nav::DoorCheckParams, searched: bool| {
        let mut p = TopoPlanner::with_waypoints(&map, opts.planner, opts.waypoints).with_door_check(doors);
        p.start(Pose { x: 1.5, y: 1.5, yaw: 0.0 }, [6.5, 1.5]).unwrap();
        let desc = vfnav_descriptor::Descriptor { v: 8, d: 5, data: code([at.x, at.y]) };
        let blocked = Feedback { action: Action::Forward, collided: true, moved_m: 0.0 };
        (0..10).any(|_| {
            p.see(&desc, searched);
            p.update(at, blocked).unwrap().no_way
        })
    };
    assert!(reported(opts.doors, false), "tracked: a press in the mouth");
    assert!(!reported(opts.doors, true), "searched: beside the jamb");
    let none = vfnav_nav::DoorCheckParams { jamb_searched_m: 0.0, ..opts.doors };
    assert!(reported(none, true), "without the allowance the same as tracked");
}

/// The robot waits 1 m before the only door, its panoramas the plan's own view (the door seen
/// open): the stays mark the door shut and, after the retry, would report no way; with
/// `stay_open_sights` (the default) the door counts as open again each time and no way is never
/// reported; without it, it is after two stays.
#[test]
fn a_stay_at_a_door_seen_open_never_reports_no_way() {
    use vfnav_nav::{Feedback, GoalPlanner};
    let map = coded_map_with_leaf();
    let opts = NavOptions::default();
    assert!(opts.doors.stay_open_sights > 0);
    let at = Pose { x: 3.0, y: 1.5, yaw: 0.0 };
    let run = |doors: vfnav_nav::DoorCheckParams| {
        let mut p = TopoPlanner::with_waypoints(&map, opts.planner, opts.waypoints).with_door_check(doors);
        p.start(Pose { x: 1.5, y: 1.5, yaw: 0.0 }, [6.5, 1.5]).unwrap();
        let desc = vfnav_descriptor::Descriptor { v: 8, d: 5, data: code([at.x, at.y]) };
        let turn = Feedback { action: Action::Left, ..Feedback::default() };
        (0..500).position(|_| {
            p.see(&desc, false);
            p.update(at, turn).unwrap().no_way
        })
    };
    assert_eq!(run(opts.doors), None, "never reported");
    let off = vfnav_nav::DoorCheckParams { stay_open_sights: 0, ..opts.doors };
    let stall = opts.doors.stall_steps as usize;
    assert_eq!(run(off), Some(2 * stall - 1), "two stays, then no way");
}

/// The topological planner fed panoramas of the leaf while the robot waits 1 m before the door:
/// the door counts as shut after `seen_steps` (once the first `SIGHT_AFTER_START` updates after
/// the start have passed) and, the only way, the goal as unreachable; fed the plan's own view,
/// nothing is marked.
#[test]
fn a_leaf_in_sight_marks_the_door_shut_and_the_plan_view_does_not() {
    use vfnav_nav::{Feedback, GoalPlanner};
    let map = coded_map_with_leaf();
    let opts = NavOptions::default();
    let at = Pose { x: 3.0, y: 1.5, yaw: 0.0 };
    let run = |view: Vec<f32>| {
        let mut p =
            TopoPlanner::with_waypoints(&map, opts.planner, opts.waypoints).with_door_check(opts.doors);
        p.start(Pose { x: 1.5, y: 1.5, yaw: 0.0 }, [6.5, 1.5]).unwrap();
        let desc = vfnav_descriptor::Descriptor { v: 8, d: 5, data: view };
        let turn = Feedback { action: Action::Left, ..Feedback::default() };
        (0..30)
            .map(|_| {
                p.see(&desc, false);
                p.update(at, turn).unwrap().no_way
            })
            .collect::<Vec<bool>>()
    };
    let seen = run(leaf_code([at.x, at.y]));
    let first = seen.iter().position(|&n| n).expect("never reported");
    let after = vfnav_nav::planners::SIGHT_AFTER_START as usize;
    assert_eq!(first + 1, after + opts.doors.seen_steps as usize, "{seen:?}");
    assert!(run(code([at.x, at.y])).iter().all(|&n| !n));
    // Off: no sight check.
    let off = vfnav_nav::DoorCheckParams { seen_steps: 0, ..opts.doors };
    let mut p = TopoPlanner::with_waypoints(&map, opts.planner, opts.waypoints).with_door_check(off);
    p.start(Pose { x: 1.5, y: 1.5, yaw: 0.0 }, [6.5, 1.5]).unwrap();
    let desc = vfnav_descriptor::Descriptor { v: 8, d: 5, data: leaf_code([at.x, at.y]) };
    for _ in 0..30 {
        p.see(&desc, false);
        assert!(!p.update(at, Feedback::default()).unwrap().no_way);
    }
}

/// [`two_rooms`] joined by two doors 0.6 m apart on their wall (x = 4: door 0 at y 0.4–1.2,
/// door 1 at y 1.8–2.6), with map descriptors from [`code`].
fn two_doors_one_wall() -> NavMap {
    let mut plan = two_rooms();
    plan.doors = vec![
        Door { a: [4.0, 0.4], b: [4.0, 1.2], open: true },
        Door { a: [4.0, 1.8], b: [4.0, 2.6], open: true },
    ];
    let map = NavMap::new(&plan).unwrap();
    let md = coded_descriptors(&map, vfnav_descriptor::sample_cells(map.building()), code);
    map.with_descriptors(md)
}

/// With `seen_apart_m`, a sighting of a door beside one already found shut does not count: the
/// robot presses the first door of its path until it is found shut, then, at the other door,
/// sees what the plan with that door closed would show. Off (0), the sighting marks it and no
/// way is left; within `seen_apart_m` of the found door (1.2 m by default) it is not marked.
#[test]
fn a_sighting_beside_a_door_found_shut_does_not_count_with_seen_apart_m() {
    use vfnav_nav::{Feedback, GoalPlanner};
    let base = two_doors_one_wall();
    let opts = NavOptions::default();
    assert_eq!(opts.doors.seen_apart_m, 1.2, "1.2 m by default");
    let (start, goal) = (Pose { x: 1.5, y: 1.5, yaw: 0.0 }, [6.5, 1.5]);
    // Which door the plan takes first, and the other one's closed view.
    let first = {
        let mut p = TopoPlanner::with_waypoints(&base, opts.planner, opts.waypoints);
        p.start(start, goal).unwrap();
        p.current().unwrap().door.unwrap()
    };
    let other = 1 - first;
    let view = coded_descriptors(&base, base.door_view_cells(other), leaf_code);
    let map = base.with_door_views(vec![(other, view)]);
    let centre_y = |d: usize| if d == 0 { 0.8 } else { 2.2 };
    let run = |doors: vfnav_nav::DoorCheckParams| {
        let mut p = TopoPlanner::with_waypoints(&map, opts.planner, opts.waypoints).with_door_check(doors);
        p.start(start, goal).unwrap();
        // Pressing into the first door, square in its mouth, facing through it.
        let press = Pose { x: 3.8, y: centre_y(first), yaw: 0.0 };
        let blocked = Feedback { action: Action::Forward, collided: true, moved_m: 0.0 };
        let mut found = false;
        for _ in 0..10 {
            p.update(press, blocked).unwrap();
            if p.current().unwrap().door == Some(other) {
                found = true;
                break;
            }
        }
        assert!(found, "the first door was never found shut");
        // Then beside the other door, seeing its leaf.
        let at = Pose { x: 3.3, y: centre_y(other), yaw: 0.0 };
        let desc = vfnav_descriptor::Descriptor { v: 8, d: 5, data: leaf_code([at.x, at.y]) };
        let turn = Feedback { action: Action::Left, ..Feedback::default() };
        (0..30).any(|_| {
            p.see(&desc, false);
            p.update(at, turn).unwrap().no_way
        })
    };
    let off = vfnav_nav::DoorCheckParams { seen_apart_m: 0.0, ..opts.doors };
    assert!(run(off), "off: the sighting marks the other door and no way is left");
    assert!(!run(opts.doors), "by default the sighting 0.6 m from the found door does not count");
    let apart = vfnav_nav::DoorCheckParams { seen_apart_m: 1.0, ..opts.doors };
    assert!(!run(apart), "within 1 m of the found door the sighting does not count");
    // A door farther from the found one than `seen_apart_m` is still found by sight.
    let close = vfnav_nav::DoorCheckParams { seen_apart_m: 0.5, ..opts.doors };
    assert!(run(close), "0.6 m apart: the sighting counts with 0.5");
}

/// Walks `loc` along `path` (each step straight on from the last point, heading +x), seeing
/// the view of `seen(k, p)` at step k; the trust after each step.
fn walk(loc: &mut MapLocalizer<'_>, path: &[Point], seen: impl Fn(usize, Point) -> Point) -> Vec<bool> {
    use vfnav_nav::PoseSource;
    let mut times = vfnav_nav::StepTimes::default();
    let mut last = path[0];
    path.iter()
        .enumerate()
        .map(|(k, &p)| {
            let desc = vfnav_descriptor::Descriptor { v: 8, d: 5, data: code(seen(k, p)) };
            let odometry = Odometry { d: vfnav_floorplan::dist(last, p), theta: 0.0, alpha: 0.0 };
            last = p;
            let input = vfnav_nav::PoseInput { odometry, descriptor: Some(&desc), truth: None };
            loc.update(&input, &mut times).unwrap();
            loc.trusted()
        })
        .collect()
}

/// After an unknown start, a few panoramas that look like another place 3.5 m away (a
/// look-alike office) restart the networks when a check reads the panorama alone; with the path
/// check the views along the way the robot came outweigh them. Seen for long enough (the robot
/// really is there now), the other place wins the path check too.
#[test]
fn a_glimpse_of_a_look_alike_does_not_outweigh_the_way_the_robot_came() {
    let map = coded_map();
    let along: Vec<Point> = (0..40).map(|k| [1.0 + 0.05 * k as f64, 1.5]).collect();
    let stay = [3.0, 1.5];
    let elsewhere = [6.5, 1.5];
    let run = |path_steps: u32, glimpse: usize| {
        let reloc = vfnav_nav::RelocParams { path_steps, ..vfnav_nav::RelocParams::default() };
        let start = Pose { x: 6.0, y: 2.0, yaw: 0.0 };
        let mut loc = MapLocalizer::new(&map, &LocalizerParams::default(), Init::Global, start)
            .unwrap()
            .with_relocalization(reloc);
        let trust = walk(&mut loc, &along, |_, p| p);
        assert!(*trust.last().unwrap(), "found on the way");
        let e = loc.localizer().estimate();
        assert!((e.x - 2.95).hypot(e.y - 1.5) < 0.5, "found: {e:?}");
        let before = loc.restarts();
        let still: Vec<Point> = vec![stay; glimpse];
        walk(&mut loc, &still, |_, _| elsewhere);
        loc.restarts() - before
    };
    assert!(run(0, 12) >= 1, "the panorama alone: restarted");
    assert_eq!(run(40, 12), 0, "the way it came outweighs a glimpse");
    assert!(run(40, 60) >= 1, "seen long enough, the other place wins");
}

/// A view code that depends on the heading too: [`code`]'s place with two more values per
/// segment that turn with it (segment `s` of 8 points at s·45°), so a panorama turned by whole
/// segments fits the map best at that rotation only (every rotation of [`code`] fits alike).
/// Seen at heading 0.
fn turned_code(p: Point) -> Vec<f32> {
    (0..8)
        .flat_map(|s| {
            let a = f64::from(s) * std::f64::consts::FRAC_PI_4;
            let place = [(p[0] * 0.6).cos(), (p[0] * 0.6).sin(), (p[1] * 0.9).cos(), (p[1] * 0.9).sin(), 0.3];
            let mut seg = place.to_vec();
            seg.extend([a.cos(), a.sin()]);
            seg.into_iter().map(|v| v as f32)
        })
        .collect()
}

/// After an unknown start, a robot carried 1.8 m across its room and driving on there (heading
/// +x, as before) is found again with the path check: the path into the best cell is turned
/// to that cell's best heading, which must be read from the global search itself (a path
/// turned 45° off runs out through the wall and fits nowhere).
#[test]
fn the_path_check_runs_the_way_along_the_best_cells_own_heading() {
    use vfnav_nav::PoseSource;
    let map = NavMap::new(&two_rooms()).unwrap();
    let md = coded_descriptors(&map, vfnav_descriptor::sample_cells(map.building()), turned_code);
    let map = map.with_descriptors(md);
    let reloc = vfnav_nav::RelocParams { path_steps: 20, ..vfnav_nav::RelocParams::default() };
    let start = Pose { x: 6.0, y: 2.0, yaw: 0.0 };
    let mut loc = MapLocalizer::new(&map, &LocalizerParams::default(), Init::Global, start)
        .unwrap()
        .with_relocalization(reloc);
    let mut times = vfnav_nav::StepTimes::default();
    let mut drive = |loc: &mut MapLocalizer<'_>, from: Point, n: usize, step: f64| {
        for k in 0..n {
            let p = [from[0] + step * k as f64, from[1]];
            let desc = vfnav_descriptor::Descriptor { v: 8, d: 7, data: turned_code(p) };
            let odometry = Odometry { d: if k == 0 { 0.0 } else { step }, theta: 0.0, alpha: 0.0 };
            let input = vfnav_nav::PoseInput { odometry, descriptor: Some(&desc), truth: None };
            loc.update(&input, &mut times).unwrap();
        }
    };
    drive(&mut loc, [0.5, 0.6], 40, 0.06);
    let e = loc.localizer().estimate();
    assert!(loc.trusted() && (e.x - 2.84).hypot(e.y - 0.6) < 1.0, "found first: {e:?}");
    let before = loc.restarts();
    drive(&mut loc, [0.6, 2.4], 50, 0.06);
    let e = loc.localizer().estimate();
    assert!(loc.restarts() > before, "carried away: noticed");
    assert!((e.x - 3.54).hypot(e.y - 2.4) < 0.5, "found again: {e:?}");
}
