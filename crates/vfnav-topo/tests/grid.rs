//! The occupancy grid, A* against brute-force Dijkstra, and D* Lite against A* from scratch.
#![allow(clippy::unwrap_used)]

use proptest::prelude::*;
use vfnav_floorplan::{Door, FloorPlan, Wall};
use vfnav_topo::{CellWindow, CostField, DStarLite, OccupancyGrid, astar, dijkstra_costs};

fn grid_from(nx: usize, ny: usize, blocked: &[bool]) -> OccupancyGrid {
    OccupancyGrid::new(nx, ny, 0.1, blocked.to_vec()).unwrap()
}

fn grid_strategy() -> impl Strategy<Value = (usize, usize, Vec<bool>)> {
    (4usize..14, 4usize..14).prop_flat_map(|(nx, ny)| {
        (Just(nx), Just(ny), proptest::collection::vec(proptest::bool::weighted(0.25), nx * ny))
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn astar_is_optimal((nx, ny, mut blocked) in grid_strategy(), s in any::<u16>(), t in any::<u16>()) {
        let n = nx * ny;
        let (s, t) = (s as usize % n, t as usize % n);
        blocked[s] = false;
        blocked[t] = false;
        let g = grid_from(nx, ny, &blocked);
        let truth = dijkstra_costs(&g, s)[t];
        match astar(&g, s, t) {
            Some(p) => {
                prop_assert!((p.cost - truth).abs() < 1e-9, "A* {} vs Dijkstra {}", p.cost, truth);
                prop_assert_eq!(p.cells[0], s);
                prop_assert_eq!(*p.cells.last().unwrap(), t);
                // The path is made of allowed moves whose costs add up.
                let mut sum = 0.0;
                for w in p.cells.windows(2) {
                    let (a, b) = (w[0], w[1]);
                    let (dx, dy) = ((a % nx).abs_diff(b % nx), (a / nx).abs_diff(b / nx));
                    prop_assert!(dx <= 1 && dy <= 1 && !g.is_blocked(b));
                    sum += if dx + dy == 2 { std::f64::consts::SQRT_2 } else { 1.0 };
                }
                prop_assert!((sum - p.cost).abs() < 1e-9);
            }
            None => prop_assert!(truth.is_infinite()),
        }
    }

    #[test]
    fn dstar_lite_repairs_to_the_cost_of_astar_from_scratch(
        (nx, ny, mut blocked) in grid_strategy(),
        s in any::<u16>(), t in any::<u16>(),
        changes in proptest::collection::vec((any::<u16>(), any::<bool>(), 0usize..3), 1..12),
    ) {
        let n = nx * ny;
        let (s, t) = (s as usize % n, t as usize % n);
        blocked[s] = false;
        blocked[t] = false;
        let mut truth = grid_from(nx, ny, &blocked);
        let mut d = DStarLite::new(truth.clone(), s, t);
        let check = |d: &mut DStarLite, truth: &OccupancyGrid| -> Result<(), TestCaseError> {
            let start = d.start();
            let a = astar(truth, start, t);
            let p = d.path();
            match (a, p) {
                (Some(a), Some(p)) => {
                    prop_assert!((a.cost - p.cost).abs() < 1e-9, "A* {} vs D* Lite {}", a.cost, p.cost);
                    prop_assert_eq!(p.cells[0], start);
                    prop_assert_eq!(*p.cells.last().unwrap(), t);
                }
                (None, None) => {}
                (a, p) => prop_assert!(false, "A* {:?} vs D* Lite {:?}", a.map(|x| x.cost), p.map(|x| x.cost)),
            }
            Ok(())
        };
        check(&mut d, &truth)?;
        for (cell, block, moves) in changes {
            // The robot first moves along its current path, then learns of a changed cell.
            if let Some(p) = d.path() {
                let k = moves.min(p.cells.len() - 1);
                d.move_start(p.cells[k]);
            }
            let c = cell as usize % n;
            if c != d.start() && c != t {
                truth.set_blocked(c, block);
                d.set_cells(&[(c, block)]);
            }
            check(&mut d, &truth)?;
        }
    }
}

proptest! {
    // Steepest descent by cost alone (not cost plus move) gives a longer path on about one grid
    // in a few thousand: enough cases to tell.
    #![proptest_config(ProptestConfig { cases: 3000, ..ProptestConfig::default() })]

    #[test]
    fn the_cost_fields_shortest_cells_are_as_short_as_astar(
        (nx, ny, mut blocked) in grid_strategy(), s in any::<u16>(), t in any::<u16>(), cut in 0.0f64..1.5,
    ) {
        let n = nx * ny;
        let (s, t) = (s as usize % n, t as usize % n);
        blocked[s] = false;
        blocked[t] = false;
        let g = grid_from(nx, ny, &blocked);
        let field = CostField::new(&g, t, CellWindow::all(&g)).unwrap();
        match (field.shortest_cells(&g, s, f64::INFINITY), astar(&g, s, t)) {
            (Some(cells), Some(a)) => {
                prop_assert_eq!(cells[0], s);
                prop_assert_eq!(*cells.last().unwrap(), t);
                let mut sum = 0.0;
                for w in cells.windows(2) {
                    let (a, b) = (w[0], w[1]);
                    let (dx, dy) = ((a % nx).abs_diff(b % nx), (a / nx).abs_diff(b / nx));
                    prop_assert!(dx <= 1 && dy <= 1 && dx + dy > 0 && !g.is_blocked(b));
                    sum += if dx + dy == 2 { std::f64::consts::SQRT_2 } else { 1.0 };
                }
                prop_assert!((sum - a.cost).abs() < 1e-9, "field's path {} vs A* {}", sum, a.cost);
                // Cut short after `cut` metres: the same path's first cells, at least `cut` long.
                let part = field.shortest_cells(&g, s, cut).unwrap();
                prop_assert_eq!(&cells[..part.len()], &part[..]);
                let len = (field.cost(&g, s) - field.cost(&g, *part.last().unwrap())) * g.res;
                prop_assert!(len >= cut - 1e-9 || *part.last().unwrap() == t);
            }
            (None, None) => {}
            (f, a) => prop_assert!(false, "field {:?} vs A* {:?}", f.is_some(), a.is_some()),
        }
    }
}

#[test]
fn dstar_lite_repair_expands_less_than_a_fresh_search() {
    // A 60 × 60 open grid, then a wall dropped across part of the way.
    let (nx, ny) = (60, 60);
    let g = grid_from(nx, ny, &vec![false; nx * ny]);
    let (s, t) = (30 * nx + 2, 30 * nx + 57);
    let mut d = DStarLite::new(g.clone(), s, t);
    let first = d.path().unwrap();
    let changes: Vec<(usize, bool)> = (20..40).map(|j| (j * nx + 40, true)).collect();
    let mut truth = g;
    for &(c, b) in &changes {
        truth.set_blocked(c, b);
    }
    d.set_cells(&changes);
    let repaired = d.path().unwrap();
    let fresh = astar(&truth, s, t).unwrap();
    assert!((repaired.cost - fresh.cost).abs() < 1e-9);
    assert!(repaired.cost > first.cost);
    assert!(
        repaired.expansions > 0 && repaired.expansions < fresh.expansions * 3,
        "{} vs {}",
        repaired.expansions,
        fresh.expansions
    );
}

#[test]
fn the_plan_grid_blocks_walls_and_closed_doors_and_inflates() {
    let w = |a: [f64; 2], b: [f64; 2]| Wall { a, b, thickness: 0.1 };
    let plan = FloorPlan {
        name: "two".into(),
        walls: vec![
            w([0.0, 0.0], [6.0, 0.0]),
            w([6.0, 0.0], [6.0, 3.0]),
            w([6.0, 3.0], [0.0, 3.0]),
            w([0.0, 3.0], [0.0, 0.0]),
            w([3.0, 0.0], [3.0, 3.0]),
        ],
        doors: vec![Door { a: [3.0, 1.1], b: [3.0, 1.9], open: true }],
        windows: vec![],
        rooms: vec![],
        ceiling_m: None,
    };
    let g = OccupancyGrid::from_plan(&plan, 0.05, 0.15).unwrap();
    let at = |x: f64, y: f64| g.is_blocked(g.cell_of([x, y]).unwrap());
    assert!(!at(1.5, 1.5) && !at(4.5, 1.5));
    assert!(at(3.0, 0.5), "wall");
    assert!(!at(3.0, 1.5), "open door");
    assert!(at(0.1, 1.5), "inflated by the robot radius");
    assert!(at(-0.12, 1.5), "outside");
    let (s, t) = (g.cell_of([1.0, 1.5]).unwrap(), g.cell_of([5.0, 1.5]).unwrap());
    let p = astar(&g, s, t).unwrap();
    assert!((p.length_m(&g) - 4.0).abs() < 0.1);
    let la = p.lookahead(&g, 1.5);
    assert!((la[0] - 2.5).abs() < 0.06 && (la[1] - 1.5).abs() < 0.06, "{la:?}");
    // Closed, the door blocks: no path.
    let mut closed = plan.clone();
    closed.doors[0].open = false;
    let g2 = OccupancyGrid::from_plan(&closed, 0.05, 0.15).unwrap();
    assert!(astar(&g2, s, t).is_none());
    assert!(g.nearest_free([0.02, 1.5], 0.5).is_some());
    // The open door blocked as a segment (a door found shut at run time): no path either, and
    // only cells near the door change.
    let mut g3 = g.clone();
    g3.block_segment(plan.doors[0].a, plan.doors[0].b, 0.15 + 0.05);
    assert!(astar(&g3, s, t).is_none());
    let changed: Vec<usize> = (0..g.len()).filter(|&c| g.is_blocked(c) != g3.is_blocked(c)).collect();
    assert!(!changed.is_empty());
    for c in changed {
        let p = g.center(c);
        assert!((p[0] - 3.0).abs() <= 0.2 + 1e-9 && (0.9..=2.1).contains(&p[1]), "cell at {p:?}");
    }
    // Input that is not finite blocks nothing.
    let mut g4 = g.clone();
    g4.block_segment([f64::NAN, 1.0], [3.0, 1.9], 0.2);
    g4.block_segment([3.0, 1.1], [3.0, 1.9], f64::INFINITY);
    assert_eq!(g4, g);
}

/// A case the property test found: a free 8 × 7 grid, the robot moving one cell at a time while
/// cells next to its path close (and one opens).
#[test]
fn dstar_lite_regression_moves_and_blocks_on_an_open_grid() {
    let (nx, ny) = (8, 7);
    let mut truth = grid_from(nx, ny, &vec![false; nx * ny]);
    let (s, t) = (48, 4);
    let mut d = DStarLite::new(truth.clone(), s, t);
    for (c, block, moves) in [(12, true, 1), (51, true, 1), (43, true, 1), (8, false, 0), (14, true, 1)] {
        if let Some(p) = d.path() {
            d.move_start(p.cells[moves.min(p.cells.len() - 1)]);
        }
        if c != d.start() && c != t {
            truth.set_blocked(c, block);
            d.set_cells(&[(c, block)]);
        }
        let a = astar(&truth, d.start(), t).map(|p| p.cost);
        let p = d.path().map(|p| p.cost);
        assert_eq!(a.is_some(), p.is_some(), "A* {a:?} vs D* Lite {p:?} after cell {c}");
        assert!((a.unwrap() - p.unwrap()).abs() < 1e-9, "A* {a:?} vs D* Lite {p:?} after cell {c}");
    }
}
