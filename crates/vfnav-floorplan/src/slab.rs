//! The plan cut into solid slabs (walls with their door and window spans carved out), which
//! rasterization, ray casting and drawing all share.

use crate::geom::{self, Point, add_scaled, dot, sub};
use crate::model::{DEFAULT_WALL_THICKNESS_M, FloorPlan};

/// What a slab is made of.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SlabKind {
    /// A piece of wall.
    Wall,
    /// A window.
    Window,
    /// A door (open or closed; see [`FloorPlan::doors`]).
    Door,
}

/// A solid rectangle around a centre-line piece: walls cut at their doors and windows, windows,
/// and doors. `index` points into the plan's `walls`, `windows` or `doors`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slab {
    /// What it is.
    pub kind: SlabKind,
    /// Index into the plan's list of that kind.
    pub index: usize,
    /// Start of the centre line (after extension).
    pub a: Point,
    /// End of the centre line (after extension).
    pub b: Point,
    /// Half the thickness.
    pub half_thickness: f64,
}

impl Slab {
    /// The four corners, counter-clockwise order not guaranteed but consecutive.
    pub fn corners(&self) -> [Point; 4] {
        let d = sub(self.b, self.a);
        let len = d[0].hypot(d[1]);
        let n = [-d[1] / len * self.half_thickness, d[0] / len * self.half_thickness];
        [
            [self.a[0] + n[0], self.a[1] + n[1]],
            [self.b[0] + n[0], self.b[1] + n[1]],
            [self.b[0] - n[0], self.b[1] - n[1]],
            [self.a[0] - n[0], self.a[1] - n[1]],
        ]
    }

    /// Whether the slab's rectangle and the open axis-aligned box `[lo, hi]` overlap
    /// (separating-axis test; touching boundaries do not count).
    pub fn overlaps_box(&self, lo: Point, hi: Point) -> bool {
        const EPS: f64 = 1e-9;
        let c = self.corners();
        let (mut xmin, mut xmax, mut ymin, mut ymax) =
            (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for p in c {
            xmin = xmin.min(p[0]);
            xmax = xmax.max(p[0]);
            ymin = ymin.min(p[1]);
            ymax = ymax.max(p[1]);
        }
        if xmax <= lo[0] + EPS || xmin >= hi[0] - EPS || ymax <= lo[1] + EPS || ymin >= hi[1] - EPS {
            return false;
        }
        let d = sub(self.b, self.a);
        let len = d[0].hypot(d[1]);
        let u = [d[0] / len, d[1] / len];
        let n = [-u[1], u[0]];
        let box_corners = [lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]];
        for (axis, lo_s, hi_s) in [
            (u, dot(self.a, u), dot(self.a, u) + len),
            (n, dot(self.a, n) - self.half_thickness, dot(self.a, n) + self.half_thickness),
        ] {
            let (mut bmin, mut bmax) = (f64::INFINITY, f64::NEG_INFINITY);
            for p in box_corners {
                let s = dot(p, axis);
                bmin = bmin.min(s);
                bmax = bmax.max(s);
            }
            if bmax <= lo_s + EPS || bmin >= hi_s - EPS {
                return false;
            }
        }
        true
    }
}

/// Half the thickness of the walls an opening (door or window) lies on, or the default.
fn opening_half_thickness(plan: &FloorPlan, p: Point, q: Point) -> f64 {
    let mut half = None::<f64>;
    for w in &plan.walls {
        let tol = (w.thickness * 0.5).max(0.05);
        if geom::span_on_wall(w.a, w.b, p, q, tol).is_some() {
            half = Some(half.map_or(w.thickness * 0.5, |h: f64| h.max(w.thickness * 0.5)));
        }
    }
    half.unwrap_or(DEFAULT_WALL_THICKNESS_M * 0.5)
}

/// Cuts the plan into slabs: each wall minus the spans of the doors and windows on it (extended
/// by half its thickness at its own ends, so that corners close), then every window and door
/// with the thickness of the wall it lies on. Slabs come in that order: walls, windows, doors.
pub fn slabs(plan: &FloorPlan) -> Vec<Slab> {
    let mut out = Vec::new();
    for (wi, w) in plan.walls.iter().enumerate() {
        let d = sub(w.b, w.a);
        let len = d[0].hypot(d[1]);
        let u = [d[0] / len, d[1] / len];
        let h = w.thickness * 0.5;
        let tol = h.max(0.05);
        let mut cuts: Vec<(f64, f64)> = plan
            .doors
            .iter()
            .map(|o| (o.a, o.b))
            .chain(plan.windows.iter().map(|o| (o.a, o.b)))
            .filter_map(|(p, q)| geom::span_on_wall(w.a, w.b, p, q, tol))
            .collect();
        cuts.sort_by(|x, y| x.0.total_cmp(&y.0));
        // Pieces between the cuts, as [start, end] along the wall.
        let mut pieces = Vec::new();
        let mut t = 0.0;
        for (c0, c1) in cuts {
            if c0 > t {
                pieces.push((t, c0));
            }
            t = t.max(c1);
        }
        if t < len {
            pieces.push((t, len));
        }
        for (t0, t1) in pieces {
            if t1 - t0 < 1e-6 {
                continue;
            }
            let s0 = if t0 <= 0.0 { -h } else { t0 };
            let s1 = if t1 >= len { len + h } else { t1 };
            out.push(Slab {
                kind: SlabKind::Wall,
                index: wi,
                a: add_scaled(w.a, s0, u),
                b: add_scaled(w.a, s1, u),
                half_thickness: h,
            });
        }
    }
    for (i, w) in plan.windows.iter().enumerate() {
        out.push(Slab {
            kind: SlabKind::Window,
            index: i,
            a: w.a,
            b: w.b,
            half_thickness: opening_half_thickness(plan, w.a, w.b),
        });
    }
    for (i, d) in plan.doors.iter().enumerate() {
        out.push(Slab {
            kind: SlabKind::Door,
            index: i,
            a: d.a,
            b: d.b,
            half_thickness: opening_half_thickness(plan, d.a, d.b),
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Door, Wall};

    fn plan_with_door() -> FloorPlan {
        FloorPlan {
            name: "t".into(),
            walls: vec![Wall { a: [0.0, 0.0], b: [6.0, 0.0], thickness: 0.2 }],
            doors: vec![Door { a: [2.0, 0.0], b: [2.9, 0.0], open: true }],
            windows: vec![],
            rooms: vec![],
            ceiling_m: None,
        }
    }

    #[test]
    fn door_cuts_wall_into_two_pieces() {
        let s = slabs(&plan_with_door());
        assert_eq!(s.len(), 3);
        assert_eq!(s[0].kind, SlabKind::Wall);
        assert!((s[0].a[0] + 0.1).abs() < 1e-12 && (s[0].b[0] - 2.0).abs() < 1e-12);
        assert!((s[1].a[0] - 2.9).abs() < 1e-12 && (s[1].b[0] - 6.1).abs() < 1e-12);
        assert_eq!(s[2].kind, SlabKind::Door);
        assert!((s[2].half_thickness - 0.1).abs() < 1e-12, "door takes the wall's thickness");
    }

    #[test]
    fn box_overlap_is_strict() {
        let s = Slab { kind: SlabKind::Wall, index: 0, a: [0.0, 0.0], b: [1.0, 0.0], half_thickness: 0.05 };
        assert!(s.overlaps_box([0.0, 0.0], [0.1, 0.1]));
        assert!(s.overlaps_box([0.0, -0.1], [0.1, 0.0]));
        assert!(!s.overlaps_box([0.0, 0.05], [0.1, 0.15]), "touching only");
        assert!(!s.overlaps_box([1.0, -0.1], [1.1, 0.1]), "past the end");
        let diag =
            Slab { kind: SlabKind::Wall, index: 0, a: [0.0, 0.0], b: [1.0, 1.0], half_thickness: 0.01 };
        assert!(diag.overlaps_box([0.45, 0.45], [0.55, 0.55]));
        assert!(!diag.overlaps_box([0.8, 0.0], [0.9, 0.1]));
    }
}
