//! The topological graph, l2t, Algorithm 1's branches, and the graphs of the committed R2V plans.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};

use vfnav_floorplan::{Building, BuildingParams, Door, FloorPlan, R2vParams, Wall, import_r2v};
use vfnav_topo::{Branch, PlannerParams, ShortTermGoalPlanner, TopoError, TopoGraph};

fn wall(a: [f64; 2], b: [f64; 2]) -> Wall {
    Wall { a, b, thickness: 0.1 }
}

/// A plan of `walls` and `doors`: no windows, the rooms found from the walls, the default ceiling.
fn plan(name: &str, walls: Vec<Wall>, doors: Vec<Door>) -> FloorPlan {
    FloorPlan { name: name.into(), walls, doors, windows: vec![], rooms: vec![], ceiling_m: None }
}

/// Four 3 × 3 m rooms in a row, A | B | C | D (x 0–3, 3–6, 6–9, 9–12): open doors A–B and
/// B–C at y 1.1–1.9, a closed door C–D, and an open exterior door in A's south wall.
fn row() -> FloorPlan {
    plan(
        "row",
        vec![
            wall([0.0, 0.0], [12.0, 0.0]),
            wall([12.0, 0.0], [12.0, 3.0]),
            wall([12.0, 3.0], [0.0, 3.0]),
            wall([0.0, 3.0], [0.0, 0.0]),
            wall([3.0, 0.0], [3.0, 3.0]),
            wall([6.0, 0.0], [6.0, 3.0]),
            wall([9.0, 0.0], [9.0, 3.0]),
        ],
        vec![
            Door { a: [3.0, 1.1], b: [3.0, 1.9], open: true },
            Door { a: [6.0, 1.1], b: [6.0, 1.9], open: true },
            Door { a: [9.0, 1.1], b: [9.0, 1.9], open: false },
            Door { a: [1.0, 0.0], b: [1.8, 0.0], open: true },
        ],
    )
}

fn room_at(g: &TopoGraph, x: f64) -> usize {
    g.l2t([x, 1.5]).unwrap()
}

#[test]
fn the_row_has_the_graph_it_should() {
    let g = TopoGraph::from_plan(row()).unwrap();
    assert_eq!(g.graph().node_count(), 4);
    // Only the two open doors between rooms are edges: not the closed one, not the exterior one.
    let mut ids: Vec<usize> = g.doors().map(|d| d.id).collect();
    ids.sort_unstable();
    assert_eq!(ids, vec![0, 1]);
    let (a, b, c, d) = (room_at(&g, 1.5), room_at(&g, 4.5), room_at(&g, 7.5), room_at(&g, 10.5));
    let e0 = g.edge(0).unwrap();
    assert_eq!(e0.rooms, [a.min(b), a.max(b)]);
    assert!((e0.width_m - 0.8).abs() < 1e-9);
    assert_eq!(g.edge(1).unwrap().rooms, [b.min(c), b.max(c)]);
    let comps = g.components();
    assert_eq!(comps.len(), 2);
    assert!(comps.iter().any(|c| c == &vec![d]));
    // Room B's two doors are 3 m apart; the geodesic between their centres inside B is 3 m
    // (the grid path, within one cell's worth).
    let rb = g.rooms().nth(b).unwrap();
    assert_eq!(rb.doors.len(), 2);
    let d01 = rb.door_distances_m[0][1];
    assert!((d01 - 3.0).abs() < 0.15, "{d01}");
}

/// A wide door over a partition (x 2–4 on y = 3, the partition x = 3 below it) joins three
/// rooms: the room above to each of the two below, each through its own half of the door, not
/// the two below to each other (the partition stands between them); the door itself once.
#[test]
fn a_door_over_a_partition_is_two_edges_and_one_door() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/plans/tests/wide-door.json");
    let plan = FloorPlan::read(&path).unwrap();
    let g = TopoGraph::from_plan(plan).unwrap();
    let rooms: Vec<usize> = [[1.5, 1.5], [4.5, 1.5], [3.0, 4.5]].iter().map(|&p| g.l2t(p).unwrap()).collect();
    let mut sorted = rooms.clone();
    sorted.sort_unstable();
    sorted.dedup();
    assert_eq!(sorted.len(), 3, "{rooms:?}");
    let (a, b, c) = (rooms[0], rooms[1], rooms[2]);
    let edges: Vec<_> = g.doors().collect();
    assert_eq!(edges.len(), 2, "{edges:?}");
    assert_eq!(g.door_ids(), vec![0]);
    assert_eq!(g.door_rooms(0), sorted);
    assert!(g.door_rooms(1).is_empty());
    // Each way through its own half: x 2–3 from A, x 3–4 from B.
    for e in &edges {
        assert!(e.rooms.contains(&c), "{e:?}");
        let x = e.center[0];
        if e.rooms.contains(&a) {
            assert!((2.0..3.0).contains(&x) && (e.center[1] - 3.0).abs() < 1e-9, "{e:?}");
        } else {
            assert!(e.rooms.contains(&b) && (3.0..=4.0).contains(&x), "{e:?}");
        }
    }
    // From A to C through A's half, the way round the partition's end from A to B through both.
    let up = g.door_path([1.5, 1.5], [3.0, 4.5]).unwrap();
    assert_eq!(up.doors, vec![0]);
    assert!(up.points[0][0] < 3.0, "{up:?}");
    let across = g.door_path([1.5, 1.5], [4.5, 1.5]).unwrap();
    assert_eq!(across.doors, vec![0, 0]);
    assert_eq!(across.rooms, vec![a, c, b]);
    assert!(across.points[0][0] < 3.0 && across.points[1][0] > 3.0, "{across:?}");
    // Algorithm 1 crossing from A: the point past the door lies above A's half.
    let past = g.past_point(0, up.points[0], a, 0.8);
    assert!((past[1] - 2.2).abs() < 1e-9 && past[0] < 3.0, "{past:?}");
}

#[test]
fn door_paths_are_shortest_and_unreachable_goals_are_errors() {
    let g = TopoGraph::from_plan(row()).unwrap();
    let p = g.door_path([1.0, 1.5], [8.0, 1.5]).unwrap();
    assert_eq!(p.doors, vec![0, 1]);
    assert_eq!(p.rooms.len(), 3);
    // 2 m to the first door, 3 m between doors, 2 m to the goal.
    assert!((p.cost_m - 7.0).abs() < 0.3, "{}", p.cost_m);
    assert_eq!(p.points[0], [3.0, 1.5]);
    let same = g.door_path([1.0, 1.5], [2.0, 2.0]).unwrap();
    assert!(same.doors.is_empty() && same.points.is_empty());
    let e = g.door_path([1.0, 1.5], [10.5, 1.5]).unwrap_err();
    assert!(matches!(e, TopoError::Unreachable { .. }), "{e}");
    assert!(e.to_string().contains("cannot be reached"), "{e}");
    assert!(matches!(g.door_path([f64::NAN, 1.0], [2.0, 2.0]).unwrap_err(), TopoError::NonFinite { .. }));
}

#[test]
fn l2t_maps_walls_doorways_and_near_outside_points_to_rooms() {
    let g = TopoGraph::from_plan(row()).unwrap();
    let (a, b) = (room_at(&g, 1.5), room_at(&g, 4.5));
    // Inside the wall between A and B, nearer A's side.
    assert_eq!(g.l2t([2.97, 0.5]).unwrap(), a);
    assert_eq!(g.l2t([3.03, 0.5]).unwrap(), b);
    // In the doorway: the room reached first through free space.
    assert_eq!(g.l2t([2.96, 1.5]).unwrap(), a);
    assert_eq!(g.l2t([3.04, 1.5]).unwrap(), b);
    // Just outside the building (an estimate can be): the nearest room.
    assert_eq!(g.l2t([4.5, -0.3]).unwrap(), b);
    // Far outside: an error naming the position.
    let e = g.l2t([40.0, 40.0]).unwrap_err();
    assert!(matches!(e, TopoError::NoRoom { .. }), "{e}");
}

#[test]
fn algorithm_1_takes_each_branch() {
    let g = TopoGraph::from_plan(row()).unwrap();
    let goal = [8.0, 1.5];
    let params = PlannerParams::default();
    // Lines 4–6: first plan from A: door 0.
    let (mut p, first) = ShortTermGoalPlanner::new(&g, params, [1.0, 1.5], goal).unwrap();
    assert_eq!((first.branch, first.door, first.point), (Branch::FirstDoor, Some(0), [3.0, 1.5]));
    // Line 14 false: still far from the door: unchanged.
    let k = p.update([1.5, 1.5]).unwrap();
    assert_eq!((k.branch, k.door), (Branch::Keep, Some(0)));
    // Door reached from A's side: the new plan's p_1 is the same door, n = 2: p_2 (door 1).
    let s = p.update([2.8, 1.5]).unwrap();
    assert_eq!((s.branch, s.door, s.point), (Branch::SkipToSecond, Some(1), [6.0, 1.5]));
    // Reaching door 1 from B's side, n = 1 after it: the final goal.
    let l = p.update([5.8, 1.5]).unwrap();
    assert_eq!((l.branch, l.door, l.point), (Branch::LastDoor, None, goal));
    // In the goal's room: the goal.
    let r = p.update([6.5, 1.5]).unwrap();
    assert_eq!((r.branch, r.point), (Branch::SameRoom, goal));
    // Within 0.3 m of the goal: arrived.
    let d = p.update([7.8, 1.5]).unwrap();
    assert!(d.arrived());
    // A tighter arrival radius: 0.25 m short is not there yet; 0.15 m short is.
    let tight = PlannerParams { arrive_m: 0.2, ..params };
    let (mut p, _) = ShortTermGoalPlanner::new(&g, tight, [6.5, 1.5], goal).unwrap();
    assert_eq!(p.update([7.75, 1.5]).unwrap().branch, Branch::SameRoom);
    assert!(p.update([7.85, 1.5]).unwrap().arrived());
    let bad = PlannerParams { arrive_m: 0.0, ..params };
    assert!(matches!(
        ShortTermGoalPlanner::new(&g, bad, [6.5, 1.5], goal).unwrap_err(),
        TopoError::Param { name: "arrive_m", .. }
    ));

    // Lines 15–16, 24: door 0 reached but the estimate is already in B: replan from B, door 1.
    let (mut p, _) = ShortTermGoalPlanner::new(&g, params, [1.0, 1.5], goal).unwrap();
    let r = p.update([3.2, 1.5]).unwrap();
    assert_eq!((r.branch, r.door), (Branch::Replan, Some(1)));

    // A forced advance (the controller stopped at door 0 while the estimate is 0.6 m short):
    // the same door comes first again, so p_2.
    let (mut p, _) = ShortTermGoalPlanner::new(&g, params, [1.0, 1.5], goal).unwrap();
    let f = p.advance([2.4, 1.5]).unwrap();
    assert_eq!((f.branch, f.door), (Branch::SkipToSecond, Some(1)));

    // Lines 2–3: start in the goal's room.
    let (_, s) = ShortTermGoalPlanner::new(&g, params, [7.0, 1.0], goal).unwrap();
    assert_eq!((s.branch, s.point), (Branch::SameRoom, goal));
}

#[test]
fn algorithm_1_errors_leave_the_state_and_push_moves_the_point() {
    let g = TopoGraph::from_plan(row()).unwrap();
    let goal = [8.0, 1.5];
    // The goal's room cannot be reached from D.
    assert!(matches!(
        ShortTermGoalPlanner::new(&g, PlannerParams::default(), [10.5, 1.5], goal).unwrap_err(),
        TopoError::Unreachable { .. }
    ));
    let (mut p, _) = ShortTermGoalPlanner::new(&g, PlannerParams::default(), [1.0, 1.5], goal).unwrap();
    // An estimate in D near... D is unreachable: error, and the planner keeps its goal.
    p.update([2.8, 1.5]).unwrap();
    assert!(p.update([f64::NAN, 0.0]).is_err());
    let k = p.update([4.5, 1.5]).unwrap();
    assert_eq!((k.branch, k.door), (Branch::Keep, Some(1)));
    let bad = PlannerParams { reach_m: 0.0, ..PlannerParams::default() };
    assert!(ShortTermGoalPlanner::new(&g, bad, [1.0, 1.5], goal).is_err());
}

#[test]
fn crossing_holds_the_point_past_the_door_until_the_next_room() {
    let g = TopoGraph::from_plan(row()).unwrap();
    let goal = [8.0, 1.5];
    let params = PlannerParams { cross_m: 0.5, ..PlannerParams::default() };
    let (mut p, first) = ShortTermGoalPlanner::new(&g, params, [1.0, 1.5], goal).unwrap();
    assert_eq!((first.branch, first.door, first.point), (Branch::FirstDoor, Some(0), [3.0, 1.5]));
    // At the door, still in A: the goal moves 0.5 m past it into B (not on to door 1).
    let c = p.update([2.8, 1.5]).unwrap();
    assert_eq!((c.branch, c.door, c.point), (Branch::Cross, Some(0), [3.5, 1.5]));
    // Still in A: kept, also when the controller calls STOP (advance).
    let k = p.update([2.9, 1.6]).unwrap();
    assert_eq!((k.branch, k.door, k.point), (Branch::Keep, Some(0), [3.5, 1.5]));
    let k = p.advance([2.9, 1.6]).unwrap();
    assert_eq!((k.branch, k.door, k.point), (Branch::Keep, Some(0), [3.5, 1.5]));
    // In B: the plan moves on to door 1, whose crossing point is in C, the goal's room.
    let r = p.update([3.1, 1.5]).unwrap();
    assert_eq!((r.branch, r.door, r.point), (Branch::Replan, Some(1), [6.0, 1.5]));
    let c = p.update([5.8, 1.4]).unwrap();
    assert_eq!((c.branch, c.door, c.point), (Branch::Cross, Some(1), [6.5, 1.5]));
    let s = p.update([6.1, 1.5]).unwrap();
    assert_eq!((s.branch, s.door, s.point), (Branch::SameRoom, None, goal));
    // Without crossing, the same walk skips to door 1 at door 0 (the paper's line 17).
    let (mut q, _) = ShortTermGoalPlanner::new(&g, PlannerParams::default(), [1.0, 1.5], goal).unwrap();
    let s = q.update([2.8, 1.5]).unwrap();
    assert_eq!((s.branch, s.door), (Branch::SkipToSecond, Some(1)));
    let bad = PlannerParams { cross_m: -0.1, ..PlannerParams::default() };
    assert!(ShortTermGoalPlanner::new(&g, bad, [1.0, 1.5], goal).is_err());
}

#[test]
fn a_position_off_the_plan_replans_from_its_room() {
    let g = TopoGraph::from_plan(row()).unwrap();
    let goal = [8.0, 1.5];
    let params = PlannerParams { replan_off_path: 3, ..PlannerParams::default() };
    // From B the first door is door 1 (B–C); the robot goes back into A.
    let (mut p, first) = ShortTermGoalPlanner::new(&g, params, [4.5, 1.5], goal).unwrap();
    assert_eq!((first.branch, first.door), (Branch::FirstDoor, Some(1)));
    // Two updates in A, one back in B, two in A: never three in a row, kept.
    for x in [1.0, 1.2, 4.5, 1.0, 1.2] {
        let k = p.update([x, 1.5]).unwrap();
        assert_eq!((k.branch, k.door), (Branch::Keep, Some(1)), "at x {x}");
    }
    // The third in a row: replanned from A.
    let r = p.update([1.0, 1.5]).unwrap();
    assert_eq!((r.branch, r.door, r.point), (Branch::Replan, Some(0), [3.0, 1.5]));
    // Back through door 0 into B 0.6 m off its centre (never within reach of it): after three
    // updates there the plan moves on from B.
    for _ in 0..2 {
        assert_eq!(p.update([3.3, 2.0]).unwrap().door, Some(0));
    }
    let r = p.update([3.3, 2.0]).unwrap();
    assert_eq!((r.branch, r.door), (Branch::Replan, Some(1)));
    // Still in B, short of door 1: kept.
    let k = p.update([4.5, 1.5]).unwrap();
    assert_eq!((k.branch, k.door), (Branch::Keep, Some(1)));
    // The paper's rule keeps door 1 from A however long.
    let (mut q, _) = ShortTermGoalPlanner::new(&g, PlannerParams::default(), [4.5, 1.5], goal).unwrap();
    for _ in 0..50 {
        let k = q.update([1.0, 1.5]).unwrap();
        assert_eq!((k.branch, k.door), (Branch::Keep, Some(1)));
    }
}

#[test]
fn the_run_off_the_plan_starts_afresh_with_each_new_door() {
    let g = TopoGraph::from_plan(row()).unwrap();
    let params = PlannerParams { replan_off_path: 4, ..PlannerParams::default() };
    // From A to C: door 0 first. Two updates in B (through door 0 without reaching its centre)...
    let (mut p, first) = ShortTermGoalPlanner::new(&g, params, [1.0, 1.5], [7.5, 1.5]).unwrap();
    assert_eq!(first.door, Some(0));
    for _ in 0..2 {
        assert_eq!(p.update([4.5, 1.5]).unwrap().branch, Branch::Keep);
    }
    // ...then a third, in B but within reach of door 0's centre: reached, and the plan from B
    // goes on through door 1.
    let r = p.update([3.2, 1.5]).unwrap();
    assert_eq!((r.branch, r.door), (Branch::Replan, Some(1)));
    // Back in A, off door 1's plan: the earlier run does not count, so four updates replan.
    for k in 0..3 {
        let u = p.update([1.0, 1.5]).unwrap();
        assert_eq!((u.branch, u.door), (Branch::Keep, Some(1)), "update {k} in A");
    }
    let r = p.update([1.0, 1.5]).unwrap();
    assert_eq!((r.branch, r.door), (Branch::Replan, Some(0)));
}

#[test]
fn json_export_has_rooms_and_doors() {
    let g = TopoGraph::from_plan(row()).unwrap();
    let v: serde_json::Value = serde_json::from_str(&g.to_json()).unwrap();
    assert_eq!(v["format"], "vfnav-topo/1");
    assert_eq!(v["plan"], "row");
    assert_eq!(v["rooms"].as_array().unwrap().len(), 4);
    assert_eq!(v["doors"].as_array().unwrap().len(), 2);
    let d = &v["doors"][0];
    assert!(d["center"].as_array().unwrap().len() == 2 && d["width_m"].as_f64().unwrap() > 0.7);
    let r =
        v["rooms"].as_array().unwrap().iter().find(|r| r["doors"].as_array().unwrap().len() == 2).unwrap();
    assert_eq!(r["door_distances_m"].as_array().unwrap().len(), 2);
    let dir = tempfile::tempdir().unwrap();
    g.write_json(&dir.path().join("g.json")).unwrap();
    vfnav_topo::draw_graph(&g).save(dir.path().join("g.png")).unwrap();
    assert!(std::fs::metadata(dir.path().join("g.png")).unwrap().len() > 1000);
}

fn r2v_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            r2v_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "txt") {
            out.push(p);
        }
    }
}

/// Components of the passable cells (interior + open doors between rooms) that hold room cells.
fn passable_room_pieces(b: &Building) -> usize {
    let spec = *b.spec();
    let mut seen = vec![false; spec.len()];
    let mut pieces = 0;
    for s in 0..spec.len() {
        if seen[s] || b.room_of_cell(s).is_none() {
            continue;
        }
        pieces += 1;
        let mut stack = vec![s];
        seen[s] = true;
        while let Some(u) = stack.pop() {
            for v in spec.neighbours4(u) {
                if !seen[v] && b.passable()[v] {
                    seen[v] = true;
                    stack.push(v);
                }
            }
        }
    }
    pieces
}

#[test]
fn every_committed_plan_gives_a_graph_connected_where_its_free_space_is() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/plans/r2v/plans");
    let mut list = Vec::new();
    r2v_files(&root, &mut list);
    assert_eq!(list.len(), 357);
    let mut exceptions = Vec::new();
    let mut connected_free = 0;
    for f in &list {
        let text = std::fs::read_to_string(f).unwrap();
        let plan = import_r2v(&text, &R2vParams { m_per_px: None, name: "r2v".into() }).unwrap().plan;
        let b = Building::new(plan, BuildingParams::default()).unwrap();
        let pieces = passable_room_pieces(&b);
        let g = TopoGraph::new(b).unwrap();
        assert!(g.graph().node_count() >= 2, "{}", f.display());
        assert!(g.graph().edge_count() >= 1, "{}", f.display());
        if pieces == 1 {
            connected_free += 1;
            if g.components().len() != 1 {
                exceptions.push(f.display().to_string());
            }
        }
    }
    // The hand-made benchmark plans too.
    let bench = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/plans/bench");
    for e in std::fs::read_dir(bench).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|e| e == "json") {
            let g = TopoGraph::from_plan(FloorPlan::read(&p).unwrap()).unwrap();
            assert_eq!(g.components().len(), 1, "{}", p.display());
        }
    }
    // Every plan whose free space (doors open) is one piece has a connected graph.
    assert!(exceptions.is_empty(), "connected free space, disconnected graph: {exceptions:?}");
    assert!(connected_free > 200, "only {connected_free} plans have one piece of free space");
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

#[test]
fn a_door_found_shut_is_planned_round_and_no_other_way_is_an_error() {
    let g = TopoGraph::from_plan(ring()).unwrap();
    let (from, to) = ([1.5, 1.5], [4.5, 1.5]);
    assert_eq!(g.door_path(from, to).unwrap().doors, vec![0]);
    let round = g.door_path_avoiding(from, to, &[0]).unwrap();
    assert_eq!(round.doors, vec![2, 3, 1]);
    assert!(round.cost_m > 7.0, "{}", round.cost_m);
    let e = g.door_path_avoiding(from, to, &[0, 2]).unwrap_err();
    assert!(matches!(e, TopoError::Unreachable { .. }), "{e}");
    // A shut door of the goal's room is avoided too.
    assert_eq!(g.door_path_avoiding(from, to, &[1]).unwrap().doors, vec![0]);

    let params = PlannerParams::default();
    let (mut p, first) = ShortTermGoalPlanner::new(&g, params, from, to).unwrap();
    assert_eq!(first.door, Some(0));
    // Stuck at door 0: the plan goes round through C and D.
    let g1 = p.mark_shut(0, [2.6, 1.5]).unwrap();
    assert_eq!((g1.door, g1.branch), (Some(2), Branch::Replan));
    assert_eq!(p.shut_doors(), &[0]);
    // Later updates keep to the way round: at door 2 the next is door 3, never door 0 again.
    assert_eq!(p.update([1.5, 2.0]).unwrap().door, Some(2));
    let at2 = p.update([1.5, 3.0]).unwrap();
    assert_eq!(at2.door, Some(3), "{at2:?}");
    // Shut again on the way round: nothing is left, the error says so and the goal stays.
    let e = p.mark_shut(3, [1.5, 4.5]).unwrap_err();
    assert!(matches!(e, TopoError::Unreachable { .. }), "{e}");
    assert_eq!(p.shut_doors(), &[0, 3]);
    // Reopened (the evidence was weak): door 0 is the way again.
    let back = p.reopen(&[0, 3], [1.5, 1.5]).unwrap();
    assert_eq!(back.door, Some(0));
    assert!(p.shut_doors().is_empty());
    // In the goal's room a shut door does not matter.
    let (mut q, _) = ShortTermGoalPlanner::new(&g, params, [4.5, 2.5], to).unwrap();
    assert_eq!(q.mark_shut(0, [4.5, 2.5]).unwrap().branch, Branch::SameRoom);
}

/// A 3 × 3 m room A (y 0–3), a hall 0.9 m deep above it (y 3–3.9), and room C above the hall
/// (y 3.9–6.9), each joined to the next by a door.
fn hall() -> FloorPlan {
    plan(
        "hall",
        vec![
            wall([0.0, 0.0], [3.0, 0.0]),
            wall([3.0, 0.0], [3.0, 6.9]),
            wall([3.0, 6.9], [0.0, 6.9]),
            wall([0.0, 6.9], [0.0, 0.0]),
            wall([0.0, 3.0], [3.0, 3.0]),
            wall([0.0, 3.9], [3.0, 3.9]),
        ],
        vec![
            Door { a: [1.1, 3.0], b: [1.9, 3.0], open: true },
            Door { a: [2.0, 3.9], b: [2.6, 3.9], open: true },
        ],
    )
}

#[test]
fn the_point_past_a_door_stays_in_a_shallow_room() {
    let g = TopoGraph::from_plan(hall()).unwrap();
    let (a, h, c) = (g.l2t([1.5, 1.5]).unwrap(), g.l2t([1.5, 3.45]).unwrap(), g.l2t([1.5, 5.0]).unwrap());
    assert!(a != h && h != c && a != c);
    // Into the hall: half way across it, not 0.8 m on in its far wall or in C.
    let p = g.past_point(0, [1.5, 3.0], h, 0.8);
    assert_eq!(g.l2t(p).unwrap(), h, "{p:?}");
    assert!((p[0] - 1.5).abs() < 1e-9 && (3.3..3.6).contains(&p[1]), "{p:?}");
    // Into a deep room: the full push, either way through the door.
    let q = g.past_point(0, [1.5, 3.0], a, 0.8);
    assert!((q[1] - 2.2).abs() < 1e-9, "{q:?}");
    let r = g.past_point(1, [2.3, 3.9], c, 0.8);
    assert!((r[1] - 4.7).abs() < 1e-9, "{r:?}");
    // No push: the door's point itself. A huge one: 0.4 m short of A's far wall, at once.
    assert_eq!(g.past_point(0, [1.5, 3.0], h, 0.0), [1.5, 3.0]);
    let far = g.past_point(0, [1.5, 3.0], a, 1e12);
    assert!(g.l2t(far).unwrap() == a && (0.3..0.6).contains(&far[1]), "{far:?}");
}

/// An L-shaped hall round a small room R: the hall's arm x 0–2, y 4–6 beside R (x 2–4, y 4–6),
/// and its body x 0–6, y 0–4 below both. R's only door is in the wall between it and the arm
/// (x = 2, y 4.8–5.6); the hall's anchor lies in its body, at x > 2, across that door's line.
fn l_hall() -> FloorPlan {
    plan(
        "l-hall",
        vec![
            wall([0.0, 0.0], [6.0, 0.0]),
            wall([6.0, 0.0], [6.0, 4.0]),
            wall([6.0, 4.0], [4.0, 4.0]),
            wall([4.0, 4.0], [4.0, 6.0]),
            wall([4.0, 6.0], [0.0, 6.0]),
            wall([0.0, 6.0], [0.0, 0.0]),
            wall([2.0, 4.0], [4.0, 4.0]),
            wall([2.0, 4.0], [2.0, 4.8]),
            wall([2.0, 5.6], [2.0, 6.0]),
        ],
        vec![Door { a: [2.0, 5.6], b: [2.0, 4.8], open: true }],
    )
}

#[test]
fn the_point_past_a_door_is_on_the_rooms_side_of_it_whatever_its_shape() {
    let g = TopoGraph::from_plan(l_hall()).unwrap();
    let (r, h) = (g.l2t([3.0, 5.0]).unwrap(), g.l2t([1.0, 5.0]).unwrap());
    assert_ne!(r, h);
    assert_eq!(g.l2t([3.0, 1.0]).unwrap(), h, "the body is the hall's");
    let anchor = g.rooms().find(|n| n.id == h).unwrap().anchor;
    assert!(anchor[0] > 2.5, "the hall's anchor lies across the door's line: {anchor:?}");
    // Out of R into the hall: into the arm, west of the door, not back into R.
    let into_hall = g.past_point(0, [2.0, 5.2], h, 0.8);
    assert!((into_hall[0] - 1.2).abs() < 1e-9 && (into_hall[1] - 5.2).abs() < 1e-9, "{into_hall:?}");
    assert_eq!(g.l2t(into_hall).unwrap(), h);
    // Out of the hall into R: east of it.
    let into_r = g.past_point(0, [2.0, 5.2], r, 0.8);
    assert!((into_r[0] - 2.8).abs() < 1e-9, "{into_r:?}");
    assert_eq!(g.l2t(into_r).unwrap(), r);
}
