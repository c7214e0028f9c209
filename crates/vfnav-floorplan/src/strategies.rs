//! proptest strategies for random valid floor plans (feature `proptest`).

use proptest::prelude::*;

use crate::model::{Door, FloorPlan, RoomLabel, Wall, Window};

fn coord() -> impl Strategy<Value = f64> {
    // Multiples of 1 cm, and arbitrary floats, within ±50 m.
    prop_oneof![(-5000i32..5000).prop_map(|c| c as f64 / 100.0), -50.0f64..50.0]
}

fn segment() -> impl Strategy<Value = ([f64; 2], [f64; 2])> {
    ((coord(), coord()), (coord(), coord()))
        .prop_map(|((ax, ay), (bx, by))| ([ax, ay], [bx, by]))
        .prop_filter("non-degenerate", |(a, b)| crate::geom::dist(*a, *b) > 1e-3)
}

/// Any valid plan: 1–12 walls, up to 6 doors, 4 windows, 4 labels, arbitrary positions.
pub fn floor_plan() -> impl Strategy<Value = FloorPlan> {
    (
        "[a-z0-9 _\\-\"\\\\é]{0,12}",
        prop::collection::vec((segment(), 0.01f64..0.5), 1..12),
        prop::collection::vec((segment(), any::<bool>()), 0..6),
        prop::collection::vec(segment(), 0..4),
        prop::collection::vec(("[a-z_]{1,10}", coord(), coord()), 0..4),
    )
        .prop_map(|(name, walls, doors, windows, rooms)| FloorPlan {
            name,
            walls: walls.into_iter().map(|((a, b), thickness)| Wall { a, b, thickness }).collect(),
            doors: doors.into_iter().map(|((a, b), open)| Door { a, b, open }).collect(),
            windows: windows.into_iter().map(|(a, b)| Window { a, b }).collect(),
            rooms: rooms.into_iter().map(|(label, x, y)| RoomLabel { label, at: [x, y] }).collect(),
            ceiling_m: None,
        })
}

/// A plan of axis-aligned rooms on a `cols × rows` lattice of `cell_m` squares, with a door in
/// every interior wall segment chosen by `doors`: a small closed building.
pub fn lattice_plan() -> impl Strategy<Value = FloorPlan> {
    (1usize..4, 1usize..4, 2.0f64..5.0, prop::collection::vec(any::<bool>(), 24)).prop_map(
        |(cols, rows, cell, doors)| {
            let (w, h) = (cols as f64 * cell, rows as f64 * cell);
            let mut walls = vec![
                Wall { a: [0.0, 0.0], b: [w, 0.0], thickness: 0.1 },
                Wall { a: [w, 0.0], b: [w, h], thickness: 0.1 },
                Wall { a: [w, h], b: [0.0, h], thickness: 0.1 },
                Wall { a: [0.0, h], b: [0.0, 0.0], thickness: 0.1 },
            ];
            let mut plan_doors = Vec::new();
            let mut k = 0;
            for c in 1..cols {
                let x = c as f64 * cell;
                walls.push(Wall { a: [x, 0.0], b: [x, h], thickness: 0.1 });
                for r in 0..rows {
                    if doors[k % doors.len()] {
                        let y = r as f64 * cell + cell * 0.5;
                        plan_doors.push(Door { a: [x, y - 0.45], b: [x, y + 0.45], open: true });
                    }
                    k += 1;
                }
            }
            for r in 1..rows {
                let y = r as f64 * cell;
                walls.push(Wall { a: [0.0, y], b: [w, y], thickness: 0.1 });
                for c in 0..cols {
                    if doors[k % doors.len()] {
                        let x = c as f64 * cell + cell * 0.5;
                        plan_doors.push(Door { a: [x - 0.45, y], b: [x + 0.45, y], open: true });
                    }
                    k += 1;
                }
            }
            FloorPlan {
                name: "lattice".into(),
                walls,
                doors: plan_doors,
                windows: vec![],
                rooms: vec![],
                ceiling_m: None,
            }
        },
    )
}
