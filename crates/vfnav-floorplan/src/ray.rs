//! 2D ray casting: a bucket grid over segments ([`SegmentIndex`], reusable for any set of
//! segments, as the simulator's furniture), and the plan's ray caster ([`RayCaster`]).

use crate::geom::{self, Point};
use crate::model::FloorPlan;
use crate::slab::SlabKind;

/// Segments in a uniform grid of buckets, for fast ray queries.
#[derive(Clone, Debug)]
pub struct SegmentIndex {
    a: Vec<Point>,
    d: Vec<Point>,
    x0: f64,
    y0: f64,
    cell: f64,
    inv_cell: f64,
    nx: usize,
    ny: usize,
    starts: Vec<u32>,
    items: Vec<u32>,
}

impl SegmentIndex {
    /// Indexes `segments` (pairs of end points) with buckets of `cell_m` metres.
    pub fn new(segments: &[(Point, Point)], cell_m: f64) -> Self {
        let cell = if cell_m.is_finite() && cell_m > 0.0 { cell_m } else { 0.5 };
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for (a, b) in segments {
            for p in [a, b] {
                for k in 0..2 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
        }
        if segments.is_empty() {
            lo = [0.0; 2];
            hi = [0.0; 2];
        }
        let x0 = lo[0] - cell * 0.5;
        let y0 = lo[1] - cell * 0.5;
        let nx = (((hi[0] - x0) / cell).floor() as usize + 1).max(1);
        let ny = (((hi[1] - y0) / cell).floor() as usize + 1).max(1);
        let inv_cell = 1.0 / cell;
        let bucket_range = |p: Point, q: Point| {
            let i0 = ((p[0].min(q[0]) - x0) * inv_cell).floor().max(0.0) as usize;
            let i1 = (((p[0].max(q[0]) - x0) * inv_cell).floor().max(0.0) as usize).min(nx - 1);
            let j0 = ((p[1].min(q[1]) - y0) * inv_cell).floor().max(0.0) as usize;
            let j1 = (((p[1].max(q[1]) - y0) * inv_cell).floor().max(0.0) as usize).min(ny - 1);
            (i0.min(nx - 1), i1, j0.min(ny - 1), j1)
        };
        // Two passes: count, then fill (compressed rows).
        let mut counts = vec![0u32; nx * ny + 1];
        let mut cells_of = Vec::with_capacity(segments.len());
        for &(a, b) in segments {
            let (i0, i1, j0, j1) = bucket_range(a, b);
            let mut list = Vec::new();
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let lo = [x0 + i as f64 * cell, y0 + j as f64 * cell];
                    if segment_touches_box(a, b, lo, [lo[0] + cell, lo[1] + cell]) {
                        list.push(j * nx + i);
                    }
                }
            }
            for &c in &list {
                counts[c + 1] += 1;
            }
            cells_of.push(list);
        }
        for c in 1..counts.len() {
            counts[c] += counts[c - 1];
        }
        let mut fill = counts.clone();
        let mut items = vec![0u32; counts[nx * ny] as usize];
        for (s, list) in cells_of.iter().enumerate() {
            for &c in list {
                items[fill[c] as usize] = s as u32;
                fill[c] += 1;
            }
        }
        Self {
            a: segments.iter().map(|s| s.0).collect(),
            d: segments.iter().map(|s| geom::sub(s.1, s.0)).collect(),
            x0,
            y0,
            cell,
            inv_cell,
            nx,
            ny,
            starts: counts,
            items,
        }
    }

    /// Number of segments.
    pub fn len(&self) -> usize {
        self.a.len()
    }

    /// Whether there are no segments.
    pub fn is_empty(&self) -> bool {
        self.a.is_empty()
    }

    /// Segment `i` as (start, end).
    pub fn segment(&self, i: usize) -> (Point, Point) {
        (self.a[i], geom::add_scaled(self.a[i], 1.0, self.d[i]))
    }

    /// Walks the ray `origin + t·dir` (`dir` of unit length) for t in (1e-9, `max_t`], calling
    /// `visit(segment, t)` for each segment it crosses, bucket by bucket in order of distance
    /// (unordered within a bucket; a hit exactly on a bucket boundary may be reported twice).
    /// When `visit` returns `true` the hit is opaque: nothing beyond it is visited.
    pub fn raycast(&self, origin: Point, dir: Point, max_t: f64, mut visit: impl FnMut(usize, f64) -> bool) {
        if self.a.is_empty() || max_t.is_nan() || max_t <= 0.0 {
            return;
        }
        // Clip the ray to the grid's box.
        let hi = [self.x0 + self.nx as f64 * self.cell, self.y0 + self.ny as f64 * self.cell];
        let lo = [self.x0, self.y0];
        let mut t0 = 0.0f64;
        let mut t1 = max_t;
        for k in 0..2 {
            if dir[k].abs() < 1e-15 {
                if origin[k] < lo[k] || origin[k] >= hi[k] {
                    return;
                }
            } else {
                let inv = 1.0 / dir[k];
                let (ta, tb) = ((lo[k] - origin[k]) * inv, (hi[k] - origin[k]) * inv);
                t0 = t0.max(ta.min(tb));
                t1 = t1.min(ta.max(tb));
            }
        }
        if t0 > t1 {
            return;
        }
        let p = geom::add_scaled(origin, t0, dir);
        let mut ix = (((p[0] - self.x0) * self.inv_cell).floor().max(0.0) as usize).min(self.nx - 1);
        let mut iy = (((p[1] - self.y0) * self.inv_cell).floor().max(0.0) as usize).min(self.ny - 1);
        let step_x: isize = if dir[0] > 0.0 { 1 } else { -1 };
        let step_y: isize = if dir[1] > 0.0 { 1 } else { -1 };
        let next_boundary = |i: usize, step: isize, o: f64, d: f64, base: f64| -> f64 {
            if d.abs() < 1e-15 {
                return f64::INFINITY;
            }
            let edge = base + (i as f64 + if step > 0 { 1.0 } else { 0.0 }) * self.cell;
            (edge - o) / d
        };
        let mut t_max_x = next_boundary(ix, step_x, origin[0], dir[0], self.x0);
        let mut t_max_y = next_boundary(iy, step_y, origin[1], dir[1], self.y0);
        let t_delta_x = if dir[0].abs() < 1e-15 { f64::INFINITY } else { self.cell / dir[0].abs() };
        let t_delta_y = if dir[1].abs() < 1e-15 { f64::INFINITY } else { self.cell / dir[1].abs() };
        let mut limit = max_t;
        let mut t_enter = t0;
        loop {
            let t_exit = t_max_x.min(t_max_y);
            let b = iy * self.nx + ix;
            let (s0, s1) = (self.starts[b] as usize, self.starts[b + 1] as usize);
            let lo_t = t_enter - 1e-9;
            let hi_t = t_exit + 1e-9;
            for &s in &self.items[s0..s1] {
                let s = s as usize;
                let d = self.d[s];
                let denom = geom::cross(dir, d);
                if denom.abs() < 1e-15 {
                    continue;
                }
                let w = geom::sub(self.a[s], origin);
                let t = geom::cross(w, d) / denom;
                if t <= 1e-9 || t > limit || t < lo_t || t > hi_t {
                    continue;
                }
                let u = geom::cross(w, dir) / denom;
                if !(-1e-12..=1.0 + 1e-12).contains(&u) {
                    continue;
                }
                if visit(s, t) {
                    limit = limit.min(t);
                }
            }
            if limit <= t_exit || t_exit >= t1 {
                return;
            }
            t_enter = t_exit;
            if t_max_x < t_max_y {
                let next = ix as isize + step_x;
                if next < 0 || next as usize >= self.nx {
                    return;
                }
                ix = next as usize;
                t_max_x += t_delta_x;
            } else {
                let next = iy as isize + step_y;
                if next < 0 || next as usize >= self.ny {
                    return;
                }
                iy = next as usize;
                t_max_y += t_delta_y;
            }
        }
    }
}

/// Whether segment `a`–`b` touches the closed box `[lo, hi]`.
fn segment_touches_box(a: Point, b: Point, lo: Point, hi: Point) -> bool {
    // Liang–Barsky clipping.
    let d = geom::sub(b, a);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..2 {
        if d[k].abs() < 1e-15 {
            if a[k] < lo[k] - 1e-9 || a[k] > hi[k] + 1e-9 {
                return false;
            }
        } else {
            let (ta, tb) = ((lo[k] - 1e-9 - a[k]) / d[k], (hi[k] + 1e-9 - a[k]) / d[k]);
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        }
    }
    t0 <= t1
}

/// What a ray met.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum HitKind {
    /// A wall face.
    Wall,
    /// A window.
    Window,
    /// A closed door.
    Door,
    /// The centre line of an open door (transparent: the ray goes on).
    OpenDoor,
}

/// One ray hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// What was hit.
    pub kind: HitKind,
    /// Distance from the ray's origin, metres.
    pub dist_m: f64,
    /// Angle between the ray and the surface normal, in [0, π/2] radians.
    pub incidence_rad: f64,
    /// Index into the plan's `walls`, `windows` or `doors`, by kind.
    pub element: usize,
}

/// Ray casting against a plan's wall faces (walls as thick rectangles cut at their doors and
/// windows), windows, closed doors, and open-door lines.
#[derive(Clone, Debug)]
pub struct RayCaster {
    index: SegmentIndex,
    tags: Vec<(HitKind, u32)>,
    normals: Vec<Point>,
}

impl RayCaster {
    /// Builds the caster for `plan`.
    pub fn new(plan: &FloorPlan) -> Self {
        let mut segments = Vec::new();
        let mut tags = Vec::new();
        for slab in crate::slab::slabs(plan) {
            let kind = match slab.kind {
                SlabKind::Wall => HitKind::Wall,
                SlabKind::Window => HitKind::Window,
                SlabKind::Door if plan.doors[slab.index].open => {
                    segments.push((slab.a, slab.b));
                    tags.push((HitKind::OpenDoor, slab.index as u32));
                    continue;
                }
                SlabKind::Door => HitKind::Door,
            };
            let c = slab.corners();
            for e in 0..4 {
                segments.push((c[e], c[(e + 1) % 4]));
                tags.push((kind, slab.index as u32));
            }
        }
        let normals = segments
            .iter()
            .map(|(a, b)| {
                let d = geom::sub(*b, *a);
                let l = d[0].hypot(d[1]);
                [-d[1] / l, d[0] / l]
            })
            .collect();
        Self { index: SegmentIndex::new(&segments, 0.5), tags, normals }
    }

    /// The segment index underneath.
    pub fn index(&self) -> &SegmentIndex {
        &self.index
    }

    fn hit(&self, s: usize, t: f64, dir: Point) -> Hit {
        let (kind, element) = self.tags[s];
        let c = geom::dot(dir, self.normals[s]).abs().min(1.0);
        Hit { kind, dist_m: t, incidence_rad: c.acos(), element: element as usize }
    }

    /// The first opaque hit (wall, window or closed door) within `max_range_m` of `origin`
    /// along bearing `yaw_rad`, or `None` when nothing is within range.
    pub fn first_hit(&self, origin: Point, yaw_rad: f64, max_range_m: f64) -> Option<Hit> {
        let dir = [yaw_rad.cos(), yaw_rad.sin()];
        let mut best: Option<(usize, f64)> = None;
        self.index.raycast(origin, dir, max_range_m, |s, t| {
            if self.tags[s].0 == HitKind::OpenDoor {
                return false;
            }
            if best.is_none_or(|(_, bt)| t < bt) {
                best = Some((s, t));
            }
            true
        });
        best.map(|(s, t)| self.hit(s, t, dir))
    }

    /// Every hit up to and including the first opaque one, sorted by distance: the open doors the
    /// ray passes through, then what stops it (if within range). Clears `out` first.
    pub fn cast(&self, origin: Point, yaw_rad: f64, max_range_m: f64, out: &mut Vec<Hit>) {
        out.clear();
        let dir = [yaw_rad.cos(), yaw_rad.sin()];
        let mut raw: Vec<(f64, usize)> = Vec::new();
        self.index.raycast(origin, dir, max_range_m, |s, t| {
            raw.push((t, s));
            self.tags[s].0 != HitKind::OpenDoor
        });
        raw.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut last_open: Option<u32> = None;
        for (t, s) in raw {
            let hit = self.hit(s, t, dir);
            if hit.kind == HitKind::OpenDoor {
                if last_open == Some(hit.element as u32) {
                    continue;
                }
                last_open = Some(hit.element as u32);
                out.push(hit);
            } else {
                out.push(hit);
                return;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Door, Wall, Window};

    fn room() -> FloorPlan {
        FloorPlan {
            name: "box".into(),
            walls: vec![
                Wall { a: [0.0, 0.0], b: [4.0, 0.0], thickness: 0.2 },
                Wall { a: [4.0, 0.0], b: [4.0, 4.0], thickness: 0.2 },
                Wall { a: [4.0, 4.0], b: [0.0, 4.0], thickness: 0.2 },
                Wall { a: [0.0, 4.0], b: [0.0, 0.0], thickness: 0.2 },
            ],
            doors: vec![Door { a: [4.0, 1.0], b: [4.0, 2.0], open: true }],
            windows: vec![Window { a: [1.0, 4.0], b: [3.0, 4.0] }],
            rooms: vec![],
            ceiling_m: None,
        }
    }

    #[test]
    fn hits_the_wall_face_not_the_centre_line() {
        let rc = RayCaster::new(&room());
        let h = rc.first_hit([2.0, 2.5], std::f64::consts::PI, 10.0).unwrap();
        assert_eq!(h.kind, HitKind::Wall);
        assert!((h.dist_m - 1.9).abs() < 1e-9, "{h:?}");
        assert!(h.incidence_rad.abs() < 1e-9);
        let h = rc.first_hit([2.0, 2.0], std::f64::consts::FRAC_PI_2, 10.0).unwrap();
        assert_eq!(h.kind, HitKind::Window);
        assert!((h.dist_m - 1.9).abs() < 1e-9);
    }

    #[test]
    fn open_door_is_seen_through() {
        let rc = RayCaster::new(&room());
        assert!(rc.first_hit([2.0, 1.5], 0.0, 10.0).is_none());
        let mut hits = Vec::new();
        rc.cast([2.0, 1.5], 0.0, 10.0, &mut hits);
        assert_eq!(hits.len(), 1);
        assert_eq!(hits[0].kind, HitKind::OpenDoor);
        assert!((hits[0].dist_m - 2.0).abs() < 1e-9);
        rc.cast([2.0, 1.5], 0.0, 1.0, &mut hits);
        assert!(hits.is_empty(), "out of range");
    }

    #[test]
    fn incidence_angle() {
        let rc = RayCaster::new(&room());
        let h = rc.first_hit([2.0, 2.0], -std::f64::consts::FRAC_PI_4 * 3.0, 10.0).unwrap();
        assert!((h.incidence_rad - std::f64::consts::FRAC_PI_4).abs() < 1e-9);
    }
}
