//! Room outlines to walls, doors and windows: the part every importer shares.
//!
//! Indoor formats draw spaces (rooms, corridors, halls) as polygons, not walls. Two spaces either
//! share an edge (one line between them) or leave a gap as thick as the wall between them. Both
//! become **one** wall: edges of different spaces that run parallel (within
//! [`OutlineParams::angle_tol_deg`]), face each other and lie within
//! [`OutlineParams::max_wall_m`] are merged, over the stretch where they overlap, into a wall on
//! their middle line as thick as the gap (at least [`OutlineParams::thickness_m`]). What is left of
//! an edge becomes a wall of its own whose inner face is the outline. Outlines that run into each
//! other by up to 0.3 m (drawn by hand) are one wall too, on their middle line. Where two *open* spaces
//! (corridors, halls, areas) share an edge, the shared stretch is an opening (a door as wide as
//! the stretch), since nothing stands between them.
//!
//! Doors and windows come as hints (a point on an outline, a path through the door, or a segment)
//! with the spaces they belong to, and are placed on the nearest wall of those spaces; the two
//! hints of one door drawn on both outlines become one door.

use vfnav_floorplan::{
    Building, BuildingParams, Door, FloorPlan, Point, RoomLabel, Side, Wall, Window, add_scaled, cross, dist,
    dist_to_segment, dot, segment_gap, sub,
};

use crate::error::{ImportError, Result};

/// The largest number of outline edges an import handles (the merge compares pairs of edges).
pub const MAX_EDGES: usize = 40_000;
/// The largest coordinate an outline may have, metres (projected systems reach 10⁷).
pub const MAX_COORD_M: f64 = 1e9;

/// One space of the input: a room, corridor, hall or area.
#[derive(Clone, Debug, PartialEq)]
pub struct Space {
    /// The outer rings, metres (closed or not: a repeated first point is dropped); usually one,
    /// more when the input draws one space's floor as several faces.
    pub outer: Vec<Vec<Point>>,
    /// Holes (columns, shafts, courtyards), metres.
    pub holes: Vec<Vec<Point>>,
    /// The label the plan gets for it (its name or number, else its kind).
    pub label: String,
    /// Corridors, halls and areas: a shared edge with another open space is an opening.
    pub open: bool,
    /// The element it came from, for messages (as `way 1234`).
    pub source: String,
}

/// Where a door or window hint is.
#[derive(Clone, Debug, PartialEq)]
pub enum HintAt {
    /// A point on (or near) an outline, as an OSM door node.
    Point(Point),
    /// A path through the door from one space to the other, as an IndoorGML transition.
    Path(Vec<Point>),
    /// The opening itself, as ZInD's door end points.
    Segment(Point, Point),
}

/// A door or a window to be placed on a wall.
#[derive(Clone, Debug, PartialEq)]
pub struct Hint {
    /// Where it is.
    pub at: HintAt,
    /// Its width, metres, if the input gives one.
    pub width_m: Option<f64>,
    /// The spaces (indices into the spaces) it belongs to; empty when unknown.
    pub spaces: Vec<usize>,
    /// The element it came from, for messages.
    pub source: String,
}

/// Knobs of [`build`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutlineParams {
    /// Parallel edges of two spaces at most this far apart are one wall, metres.
    pub max_wall_m: f64,
    /// Thickness of walls from a single edge, and the least thickness of any wall, metres.
    pub thickness_m: f64,
    /// Width of a door whose input gives none, metres.
    pub door_width_m: f64,
    /// Width of a window whose input gives none, metres.
    pub window_width_m: f64,
    /// Edges within this angle are parallel, degrees.
    pub angle_tol_deg: f64,
    /// A door point farther than this from every wall of its spaces is not placed, metres.
    pub max_door_offset_m: f64,
}

impl Default for OutlineParams {
    fn default() -> Self {
        Self {
            max_wall_m: 0.6,
            thickness_m: 0.1,
            door_width_m: 0.9,
            window_width_m: 1.2,
            angle_tol_deg: 3.0,
            max_door_offset_m: 0.5,
        }
    }
}

impl OutlineParams {
    fn check(&self) -> Result<()> {
        let ok = |name: &str, v: f64, lo: f64, hi: f64| -> Result<()> {
            if v.is_finite() && (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(ImportError::Choice(format!("{name} must be between {lo} and {hi}, got {v}")))
            }
        };
        ok("the wall gap (max_wall_m)", self.max_wall_m, 0.0, 2.0)?;
        ok("the wall thickness (thickness_m)", self.thickness_m, 0.01, 1.0)?;
        ok("the door width (door_width_m)", self.door_width_m, 0.3, 5.0)?;
        ok("the window width (window_width_m)", self.window_width_m, 0.1, 10.0)?;
        ok("the angle tolerance (angle_tol_deg)", self.angle_tol_deg, 0.0, 15.0)?;
        ok("the door offset (max_door_offset_m)", self.max_door_offset_m, 0.0, 5.0)
    }
}

/// What [`build`] made, and what it could not use.
#[derive(Clone, Debug)]
pub struct Outlined {
    /// The plan, moved so that its bounding box starts at (0, 0).
    pub plan: FloorPlan,
    /// What was subtracted from the input's coordinates, metres.
    pub origin: Point,
    /// Spaces used.
    pub spaces: usize,
    /// Doors from hints (after the two sides of a door were made one).
    pub doors: usize,
    /// Openings between open spaces.
    pub openings: usize,
    /// Windows placed.
    pub windows: usize,
    /// Everything skipped or suspicious, one line each.
    pub warnings: Vec<String>,
}

/// How a piece of a merged outline ends up in the plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum PieceKind {
    Wall,
    Opening,
}

/// A straight piece of wall (or opening) made from one edge or a merged pair.
#[derive(Clone, Debug)]
struct Piece {
    a: Point,
    b: Point,
    thickness: f64,
    spaces: Vec<usize>,
    kind: PieceKind,
    /// Made from an edge with nothing across it (an outer wall).
    single: bool,
}

impl Piece {
    fn len(&self) -> f64 {
        dist(self.a, self.b)
    }
    fn unit(&self) -> Point {
        let d = sub(self.b, self.a);
        let l = d[0].hypot(d[1]);
        [d[0] / l, d[1] / l]
    }
}

#[derive(Clone, Debug)]
struct Edge {
    space: usize,
    a: Point,
    u: Point,
    len: f64,
    /// Unit normal pointing into the space.
    n_in: Point,
}

impl Edge {
    fn at(&self, t: f64) -> Point {
        add_scaled(self.a, t, self.u)
    }
    fn b(&self) -> Point {
        self.at(self.len)
    }
}

/// A ring without its closing point, repeated points or straight-through vertices.
pub(crate) fn clean_ring(ring: &[Point]) -> Vec<Point> {
    let mut pts: Vec<Point> = Vec::with_capacity(ring.len());
    for &p in ring {
        if pts.last().is_none_or(|&q| dist(p, q) > 1e-3) {
            pts.push(p);
        }
    }
    while pts.len() > 1 && dist(pts[0], pts[pts.len() - 1]) <= 1e-3 {
        pts.pop();
    }
    // Drop vertices that lie on the line of their neighbours (within 1 mm).
    let mut changed = true;
    while changed && pts.len() > 3 {
        changed = false;
        let n = pts.len();
        for i in 0..n {
            let (p, q, r) = (pts[(i + n - 1) % n], pts[i], pts[(i + 1) % n]);
            let pr = dist(p, r);
            if pr > 0.0 && (cross(sub(r, p), sub(q, p)) / pr).abs() < 1e-3 && dot(sub(q, p), sub(r, q)) > 0.0
            {
                pts.remove(i);
                changed = true;
                break;
            }
        }
    }
    pts
}

/// Twice the signed area of a ring (counter-clockwise positive), m².
pub(crate) fn area2(ring: &[Point]) -> f64 {
    let n = ring.len();
    (0..n).map(|i| cross(ring[i], ring[(i + 1) % n])).sum()
}

/// Whether `p` lies inside the ring (even-odd rule).
pub(crate) fn in_ring(ring: &[Point], p: Point) -> bool {
    let n = ring.len();
    let mut inside = false;
    let mut j = n.wrapping_sub(1);
    for i in 0..n {
        let (a, b) = (ring[i], ring[j]);
        if (a[1] > p[1]) != (b[1] > p[1]) && p[0] < (b[0] - a[0]) * (p[1] - a[1]) / (b[1] - a[1]) + a[0] {
            inside = !inside;
        }
        j = i;
    }
    inside
}

fn in_space(space: &Space, p: Point) -> bool {
    space.outer.iter().any(|r| in_ring(r, p)) && !space.holes.iter().any(|h| in_ring(h, p))
}

/// A point well inside the space: the centroid if it is inside, else the middle of the widest
/// stretch of the horizontal line through the middle of the bounding box (or of a line near it).
pub(crate) fn interior_point(space: &Space) -> Option<Point> {
    let ring = space.outer.iter().max_by(|a, b| area2(a).abs().total_cmp(&area2(b).abs()))?;
    let a2 = area2(ring);
    if a2.abs() > 1e-12 {
        let n = ring.len();
        let (mut cx, mut cy) = (0.0, 0.0);
        for i in 0..n {
            let (p, q) = (ring[i], ring[(i + 1) % n]);
            let c = cross(p, q);
            cx += (p[0] + q[0]) * c;
            cy += (p[1] + q[1]) * c;
        }
        let c = [cx / (3.0 * a2), cy / (3.0 * a2)];
        if in_space(space, c) {
            return Some(c);
        }
    }
    let (ylo, yhi) =
        ring.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p[1]), hi.max(p[1])));
    for k in [0.5, 0.3, 0.7, 0.15, 0.85] {
        let y = ylo + (yhi - ylo) * k;
        let mut xs: Vec<f64> = Vec::new();
        for r in space.outer.iter().chain(space.holes.iter()) {
            let n = r.len();
            for i in 0..n {
                let (p, q) = (r[i], r[(i + 1) % n]);
                if (p[1] > y) != (q[1] > y) {
                    xs.push(p[0] + (y - p[1]) * (q[0] - p[0]) / (q[1] - p[1]));
                }
            }
        }
        xs.sort_by(f64::total_cmp);
        let best = xs.chunks_exact(2).max_by(|u, v| (u[1] - u[0]).total_cmp(&(v[1] - v[0])));
        if let Some(w) = best {
            let p = [(w[0] + w[1]) * 0.5, y];
            if in_space(space, p) {
                return Some(p);
            }
        }
    }
    None
}

/// The edges of every ring of every space, with the side the space is on.
fn edges_of(spaces: &[Space]) -> Vec<Edge> {
    let mut out = Vec::new();
    for (si, s) in spaces.iter().enumerate() {
        for r in s.outer.iter().chain(s.holes.iter()) {
            let n = r.len();
            for i in 0..n {
                let (a, b) = (r[i], r[(i + 1) % n]);
                let len = dist(a, b);
                if len < 1e-3 {
                    continue;
                }
                let u = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
                let left = [-u[1], u[0]];
                let mid = add_scaled(a, len * 0.5, u);
                let probe = 0.002_f64.min(len * 0.01).max(1e-4);
                let n_in = if in_space(s, add_scaled(mid, probe, left)) { left } else { [u[1], -u[0]] };
                out.push(Edge { space: si, a, u, len, n_in });
            }
        }
    }
    out
}

/// `[lo, hi]` intervals minus the union of `cuts`, pieces shorter than `min` dropped.
fn subtract(lo: f64, hi: f64, cuts: &mut [(f64, f64)], min: f64) -> Vec<(f64, f64)> {
    cuts.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut out = Vec::new();
    let mut t = lo;
    for &(c0, c1) in cuts.iter() {
        if c0 - t > min {
            out.push((t, c0));
        }
        t = t.max(c1);
    }
    if hi - t > min {
        out.push((t, hi));
    }
    out
}

/// Merges the outlines into pieces of wall and openings.
fn merge(spaces: &[Space], edges: &[Edge], p: &OutlineParams) -> Vec<Piece> {
    const COINCIDENT_M: f64 = 0.03;
    const MIN_OVERLAP_M: f64 = 0.05;
    const MAX_OVERLAP_M: f64 = 0.3;
    let sin_tol = p.angle_tol_deg.to_radians().sin();
    let mut covered: Vec<Vec<(f64, f64)>> = vec![Vec::new(); edges.len()];
    let mut pieces = Vec::new();
    // Bounding boxes grown by the wall gap, to skip far pairs quickly.
    let boxes: Vec<(Point, Point)> = edges
        .iter()
        .map(|e| {
            let b = e.b();
            (
                [e.a[0].min(b[0]) - p.max_wall_m, e.a[1].min(b[1]) - p.max_wall_m],
                [e.a[0].max(b[0]) + p.max_wall_m, e.a[1].max(b[1]) + p.max_wall_m],
            )
        })
        .collect();
    let mut order: Vec<usize> = (0..edges.len()).collect();
    order.sort_by(|&i, &j| boxes[i].0[0].total_cmp(&boxes[j].0[0]));
    for (oi, &i) in order.iter().enumerate() {
        let ei = &edges[i];
        for &j in &order[oi + 1..] {
            if boxes[j].0[0] > boxes[i].1[0] {
                break;
            }
            if boxes[j].0[1] > boxes[i].1[1] || boxes[j].1[1] < boxes[i].0[1] {
                continue;
            }
            let ej = &edges[j];
            if cross(ei.u, ej.u).abs() > sin_tol {
                continue;
            }
            let left = [-ei.u[1], ei.u[0]];
            let (ja, jb) = (ej.a, ej.b());
            let (sa, sb) = (cross(ei.u, sub(ja, ei.a)), cross(ei.u, sub(jb, ei.a)));
            if sa.abs() > p.max_wall_m + 1e-9 || sb.abs() > p.max_wall_m + 1e-9 {
                continue;
            }
            let (ta, tb) = (dot(sub(ja, ei.a), ei.u), dot(sub(jb, ei.a), ei.u));
            let lo = ta.min(tb).max(0.0);
            let hi = ta.max(tb).min(ei.len);
            if hi - lo < MIN_OVERLAP_M {
                continue;
            }
            let s_at =
                |t: f64| if (tb - ta).abs() < 1e-12 { sa } else { sa + (sb - sa) * (t - ta) / (tb - ta) };
            let (g0, g1) = (s_at(lo), s_at(hi));
            let coincident = g0.abs().max(g1.abs()) <= COINCIDENT_M;
            let same = ei.space == ej.space;
            if same && !(coincident && dot(ei.n_in, ej.n_in) < 0.0) {
                continue;
            }
            // Back to back (a wall gap), or overlapping a little (outlines drawn by hand that run
            // into each other): both are one wall; anything else (one space beside the other
            // on the same side) is not.
            let mut overlapping = false;
            if !coincident {
                let sigma = (g0 + g1).signum();
                let (i_away, j_away) = (dot(ei.n_in, left) * sigma < 0.0, dot(ej.n_in, left) * sigma > 0.0);
                overlapping = !i_away && !j_away && g0.abs().max(g1.abs()) <= MAX_OVERLAP_M;
                if !(overlapping || i_away && j_away) {
                    continue;
                }
            }
            let (pi0, pi1) = (ei.at(lo), ei.at(hi));
            covered[i].push((lo, hi));
            let (tj0, tj1) = (dot(sub(pi0, ej.a), ej.u), dot(sub(pi1, ej.a), ej.u));
            covered[j].push((tj0.min(tj1).max(0.0), tj0.max(tj1).min(ej.len)));
            if same {
                // Two faces of one space's floor meet here: no wall.
                continue;
            }
            let both_open = spaces[ei.space].open && spaces[ej.space].open;
            pieces.push(Piece {
                a: add_scaled(pi0, g0 * 0.5, left),
                b: add_scaled(pi1, g1 * 0.5, left),
                thickness: if overlapping {
                    p.thickness_m
                } else {
                    g0.abs().max(g1.abs()).max(p.thickness_m)
                },
                spaces: vec![ei.space, ej.space],
                kind: if coincident && both_open { PieceKind::Opening } else { PieceKind::Wall },
                single: false,
            });
        }
    }
    let h = p.thickness_m * 0.5;
    for (e, cuts) in edges.iter().zip(covered.iter_mut()) {
        for (t0, t1) in subtract(0.0, e.len, cuts, 0.02) {
            pieces.push(Piece {
                a: add_scaled(e.at(t0), -h, e.n_in),
                b: add_scaled(e.at(t1), -h, e.n_in),
                thickness: p.thickness_m,
                spaces: vec![e.space],
                kind: PieceKind::Wall,
                single: true,
            });
        }
    }
    pieces
}

/// A door or window placed on a piece: `[t0, t1]` along it.
#[derive(Clone, Debug)]
struct Placed {
    piece: usize,
    t0: f64,
    t1: f64,
}

/// Where the hint goes: the piece, the centre along it and the width.
fn place(
    hint: &Hint,
    pieces: &[Piece],
    p: &OutlineParams,
    default_width: f64,
    windows: bool,
) -> Option<Placed> {
    let mut best: Option<(usize, f64, usize, f64, f64)> = None; // (shared, dist, piece, t, width)
    for (k, pc) in pieces.iter().enumerate() {
        if pc.kind != PieceKind::Wall || (windows && !pc.single) {
            continue;
        }
        let shared = hint.spaces.iter().filter(|s| pc.spaces.contains(s)).count();
        if !hint.spaces.is_empty() && shared == 0 {
            continue;
        }
        let u = pc.unit();
        let (d, centre, width, limit) = match &hint.at {
            HintAt::Point(q) => (
                dist_to_segment(*q, pc.a, pc.b),
                *q,
                hint.width_m.unwrap_or(default_width),
                p.max_door_offset_m + pc.thickness * 0.5,
            ),
            HintAt::Path(path) => {
                let mut g = (f64::INFINITY, pc.a);
                for w in path.windows(2) {
                    let (dd, at) = segment_gap(pc.a, pc.b, w[0], w[1]);
                    if dd < g.0 {
                        g = (dd, at);
                    }
                }
                if path.len() == 1 {
                    g = (dist_to_segment(path[0], pc.a, pc.b), path[0]);
                }
                let limit = if shared >= 2 { 1.5 } else { p.max_door_offset_m + pc.thickness * 0.5 };
                (g.0, g.1, hint.width_m.unwrap_or(default_width), limit)
            }
            HintAt::Segment(a, b) => {
                let e = sub(*b, *a);
                let el = e[0].hypot(e[1]);
                if el < 1e-6 || cross(u, e).abs() / el > 0.1 {
                    continue;
                }
                let m = add_scaled(*a, 0.5, e);
                (
                    dist_to_segment(m, pc.a, pc.b),
                    m,
                    hint.width_m.unwrap_or(dot(e, u).abs()),
                    p.max_door_offset_m + pc.thickness * 0.5,
                )
            }
        };
        if d > limit {
            continue;
        }
        let t = dot(sub(centre, pc.a), u);
        let better = match best {
            None => true,
            Some((bs, bd, ..)) => shared > bs || (shared == bs && d < bd - 1e-9),
        };
        if better {
            best = Some((shared, d, k, t, width));
        }
    }
    let (_, _, k, t, width) = best?;
    let len = pieces[k].len();
    // A hint far off or degenerate (huge or repeated coordinates) is not placed.
    if !(len.is_finite() && t.is_finite()) {
        return None;
    }
    let width = if width.is_finite() && width > 0.0 { width } else { default_width };
    // At least 0.1 m, at most the piece less 2 cm (a piece shorter than that takes it whole).
    let w = width.max(0.1).min((len - 0.02).max(0.02));
    let lo = w * 0.5 + 0.01;
    let c = t.max(lo).min((len - w * 0.5 - 0.01).max(lo));
    Some(Placed { piece: k, t0: (c - w * 0.5).max(0.0), t1: (c + w * 0.5).min(len) })
}

/// Places hints, making overlapping ones on the same piece one; unplaced hints become warnings.
fn place_all(
    hints: &[Hint],
    pieces: &[Piece],
    p: &OutlineParams,
    windows: bool,
    warnings: &mut Vec<String>,
) -> Vec<Placed> {
    let what = if windows { "window" } else { "door" };
    let default_width = if windows { p.window_width_m } else { p.door_width_m };
    let mut placed: Vec<Placed> = Vec::new();
    for h in hints {
        match place(h, pieces, p, default_width, windows) {
            Some(pl) => placed.push(pl),
            None => warnings
                .push(format!("{}: no wall of its spaces within reach; this {what} was skipped", h.source)),
        }
    }
    placed.sort_by(|x, y| x.piece.cmp(&y.piece).then(x.t0.total_cmp(&y.t0)));
    let mut out: Vec<Placed> = Vec::new();
    for pl in placed {
        match out.last_mut() {
            Some(last) if last.piece == pl.piece && pl.t0 < last.t1 => last.t1 = last.t1.max(pl.t1),
            _ => out.push(pl),
        }
    }
    out
}

/// Builds a plan from spaces and door and window hints; see the module documentation.
pub fn build(
    name: &str,
    spaces: &[Space],
    doors: &[Hint],
    windows: &[Hint],
    params: &OutlineParams,
) -> Result<Outlined> {
    params.check()?;
    let mut warnings = Vec::new();
    let mut used: Vec<Space> = Vec::new();
    let mut remap = vec![usize::MAX; spaces.len()];
    for (i, s) in spaces.iter().enumerate() {
        if s.outer
            .iter()
            .chain(s.holes.iter())
            .flatten()
            .any(|q| !(q[0].abs() <= MAX_COORD_M && q[1].abs() <= MAX_COORD_M))
        {
            return Err(ImportError::element(
                &s.source,
                format!("has a coordinate that is not a number of at most {MAX_COORD_M:e} m"),
            ));
        }
        let outer: Vec<Vec<Point>> =
            s.outer.iter().map(|r| clean_ring(r)).filter(|r| r.len() >= 3 && area2(r).abs() > 1e-3).collect();
        if outer.iter().map(|r| area2(r).abs() * 0.5).sum::<f64>() < 0.05 {
            warnings.push(format!("{}: its outline encloses no area; skipped", s.source));
            continue;
        }
        let holes =
            s.holes.iter().map(|h| clean_ring(h)).filter(|h| h.len() >= 3 && area2(h).abs() > 1e-3).collect();
        remap[i] = used.len();
        used.push(Space { outer, holes, ..s.clone() });
    }
    if used.is_empty() {
        return Err(ImportError::Empty("no space with an outline that encloses an area".into()));
    }
    let n_edges: usize = used.iter().flat_map(|s| s.outer.iter().chain(s.holes.iter())).map(Vec::len).sum();
    if n_edges > MAX_EDGES {
        return Err(ImportError::TooLarge { what: format!("{n_edges} outline edges"), limit: MAX_EDGES });
    }
    let edges = edges_of(&used);
    let pieces = merge(&used, &edges, params);
    let remap_hints = |hints: &[Hint]| -> Vec<Hint> {
        hints
            .iter()
            .map(|h| Hint {
                spaces: h
                    .spaces
                    .iter()
                    .filter_map(|&s| remap.get(s).copied().filter(|&r| r != usize::MAX))
                    .collect(),
                ..h.clone()
            })
            .collect()
    };
    let door_hints = remap_hints(doors);
    let window_hints = remap_hints(windows);
    let placed_doors = place_all(&door_hints, &pieces, params, false, &mut warnings);
    let placed_windows = place_all(&window_hints, &pieces, params, true, &mut warnings);

    let (lo, _) = {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for q in used.iter().flat_map(|s| s.outer.iter().flatten()) {
            lo = [lo[0].min(q[0]), lo[1].min(q[1])];
            hi = [hi[0].max(q[0]), hi[1].max(q[1])];
        }
        (lo, hi)
    };
    let origin = [lo[0].floor(), lo[1].floor()];
    let m = |q: Point| [q[0] - origin[0], q[1] - origin[1]];
    let span = |pc: &Piece, t0: f64, t1: f64| {
        let u = pc.unit();
        (m(add_scaled(pc.a, t0, u)), m(add_scaled(pc.a, t1, u)))
    };
    let mut plan = FloorPlan {
        name: name.to_string(),
        walls: vec![],
        doors: vec![],
        windows: vec![],
        rooms: vec![],
        ceiling_m: None,
    };
    let mut openings = 0;
    for pc in &pieces {
        match pc.kind {
            PieceKind::Wall => plan.walls.push(Wall { a: m(pc.a), b: m(pc.b), thickness: pc.thickness }),
            PieceKind::Opening => {
                openings += 1;
                plan.doors.push(Door { a: m(pc.a), b: m(pc.b), open: true });
            }
        }
    }
    for d in &placed_doors {
        let (a, b) = span(&pieces[d.piece], d.t0, d.t1);
        plan.doors.push(Door { a, b, open: true });
    }
    for w in &placed_windows {
        let (a, b) = span(&pieces[w.piece], w.t0, w.t1);
        plan.windows.push(Window { a, b });
    }
    for s in &used {
        match interior_point(s) {
            Some(at) => plan.rooms.push(RoomLabel { label: s.label.clone(), at: m(at) }),
            None => {
                warnings.push(format!("{}: no point inside its outline was found for its label", s.source))
            }
        }
    }
    plan.validate()?;
    Ok(Outlined {
        plan,
        origin,
        spaces: used.len(),
        doors: placed_doors.len(),
        openings,
        windows: placed_windows.len(),
        warnings,
    })
}

/// What the plan's own analysis (its rooms and doors on a grid) says of an imported plan.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PlanCheck {
    /// Rooms found on the grid.
    pub rooms: usize,
    /// Doors that join two rooms.
    pub doors_between_rooms: usize,
    /// Doors that lead outside.
    pub exterior_doors: usize,
    /// Doors that join nothing on one side (a hint on an outer wall, or off its wall).
    pub doors_to_nothing: usize,
    /// Rooms that hold no space's label: gaps between outlines wider than the wall gap.
    pub rooms_without_space: usize,
    /// Rooms that hold the labels of several spaces: outlines that leak into each other.
    pub rooms_with_several_spaces: usize,
}

/// Analyses the plan as the rest of vfnav will ([`Building`] at 0.1 m).
pub fn check(plan: &FloorPlan) -> Result<PlanCheck> {
    let b = Building::new(plan.clone(), BuildingParams::default())?;
    let mut c = PlanCheck {
        rooms: b.rooms().len(),
        doors_between_rooms: 0,
        exterior_doors: 0,
        doors_to_nothing: 0,
        rooms_without_space: b.rooms().iter().filter(|r| r.labels.is_empty()).count(),
        rooms_with_several_spaces: b.rooms().iter().filter(|r| r.labels.len() > 1).count(),
    };
    for d in b.doors() {
        if d.rooms().is_some() {
            c.doors_between_rooms += 1;
        } else if d.is_exterior() {
            c.exterior_doors += 1;
        } else if d.sides.contains(&Side::Nothing) || d.sides[0] == d.sides[1] {
            c.doors_to_nothing += 1;
        }
    }
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(x0: f64, y0: f64, x1: f64, y1: f64, label: &str, open: bool) -> Space {
        Space {
            outer: vec![vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]],
            holes: vec![],
            label: label.into(),
            open,
            source: format!("space {label}"),
        }
    }

    #[test]
    fn shared_edge_and_wall_gap_both_become_one_wall() {
        for gap in [0.0, 0.25] {
            let spaces = [rect(0.0, 0.0, 4.0, 3.0, "a", false), rect(4.0 + gap, 0.0, 8.0, 3.0, "b", false)];
            let door =
                Hint { at: HintAt::Point([4.0, 1.5]), width_m: None, spaces: vec![0, 1], source: "d".into() };
            let out = build("t", &spaces, &[door], &[], &OutlineParams::default()).expect("built");
            let shared: Vec<&Wall> = out
                .plan
                .walls
                .iter()
                .filter(|w| (w.a[0] - w.b[0]).abs() < 1e-9 && w.a[0] > 3.5 && w.a[0] < 4.5 + gap)
                .collect();
            assert_eq!(shared.len(), 1, "gap {gap}: one wall between the rooms, got {shared:?}");
            assert!((shared[0].thickness - gap.max(0.1)).abs() < 1e-9, "as thick as the gap");
            let c = check(&out.plan).expect("checked");
            assert_eq!(
                (c.rooms, c.doors_between_rooms, c.rooms_without_space),
                (2, 1, 0),
                "gap {gap}: {c:?}"
            );
        }
    }

    #[test]
    fn outlines_running_into_each_other_are_one_wall_and_the_door_joins_them() {
        let spaces = [rect(0.0, 0.0, 4.0, 3.0, "a", false), rect(3.9, 0.0, 8.0, 3.0, "b", false)];
        let door = Hint { at: HintAt::Point([4.0, 1.5]), width_m: None, spaces: vec![0], source: "d".into() };
        let out = build("t", &spaces, &[door], &[], &OutlineParams::default()).expect("built");
        let c = check(&out.plan).expect("checked");
        assert_eq!((c.rooms, c.doors_between_rooms), (2, 1), "{c:?}");
    }

    #[test]
    fn two_hints_of_one_door_make_one_door() {
        let spaces = [rect(0.0, 0.0, 4.0, 3.0, "a", false), rect(4.2, 0.0, 8.0, 3.0, "b", false)];
        let hints = [
            Hint { at: HintAt::Point([4.0, 1.5]), width_m: Some(0.9), spaces: vec![0], source: "n1".into() },
            Hint { at: HintAt::Point([4.2, 1.55]), width_m: Some(0.9), spaces: vec![1], source: "n2".into() },
        ];
        let out = build("t", &spaces, &hints, &[], &OutlineParams::default()).expect("built");
        assert_eq!(out.doors, 1);
        assert_eq!(out.plan.doors.len(), 1);
    }

    #[test]
    fn open_spaces_sharing_an_edge_get_an_opening() {
        let spaces =
            [rect(0.0, 0.0, 10.0, 2.0, "corridor", true), rect(10.0, 0.0, 20.0, 2.0, "corridor", true)];
        let out = build("t", &spaces, &[], &[], &OutlineParams::default()).expect("built");
        assert_eq!(out.openings, 1);
        let c = check(&out.plan).expect("checked");
        assert_eq!((c.rooms, c.doors_between_rooms), (2, 1));
    }

    #[test]
    fn a_door_far_from_its_walls_is_a_warning_not_a_door() {
        let spaces = [rect(0.0, 0.0, 4.0, 3.0, "a", false)];
        let far =
            Hint { at: HintAt::Point([40.0, 1.5]), width_m: None, spaces: vec![0], source: "node 7".into() };
        let out = build("t", &spaces, &[far], &[], &OutlineParams::default()).expect("built");
        assert!(out.plan.doors.is_empty());
        assert!(out.warnings.iter().any(|w| w.starts_with("node 7:")), "{:?}", out.warnings);
    }

    #[test]
    fn a_door_on_a_wall_piece_shorter_than_a_door_takes_the_piece() {
        // Two rooms sharing only 5 cm of edge: the door hint lands on that stub.
        let spaces = [rect(0.0, 0.0, 4.0, 3.0, "a", false), rect(4.0, 2.95, 8.0, 6.0, "b", false)];
        let door =
            Hint { at: HintAt::Point([4.0, 2.97]), width_m: None, spaces: vec![0, 1], source: "d".into() };
        let out = build("t", &spaces, &[door], &[], &OutlineParams::default()).expect("built");
        assert!(out.plan.doors.iter().all(|d| vfnav_floorplan::dist(d.a, d.b) <= 0.9 + 1e-9));
    }

    #[test]
    fn l_shaped_room_label_lies_inside() {
        let s = Space {
            outer: vec![vec![[0.0, 0.0], [4.0, 0.0], [4.0, 1.0], [1.0, 1.0], [1.0, 4.0], [0.0, 4.0]]],
            holes: vec![],
            label: "l".into(),
            open: false,
            source: "l".into(),
        };
        let p = interior_point(&s).expect("a point");
        assert!(in_ring(&s.outer[0], p), "{p:?}");
    }

    #[test]
    fn nothing_to_build_is_refused() {
        let flat = Space {
            outer: vec![vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]],
            holes: vec![],
            label: "x".into(),
            open: false,
            source: "way 1".into(),
        };
        let e = build("t", &[flat], &[], &[], &OutlineParams::default()).expect_err("refused");
        assert!(e.to_string().contains("no space"), "{e}");
    }
}
