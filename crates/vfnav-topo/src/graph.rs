//! The topological graph of §4.3: rooms as nodes, doors as edges, built from a
//! [`vfnav_floorplan::Building`] (rooms = connected free space with doors closed).

use std::collections::{BinaryHeap, HashMap};
use std::path::Path;

use petgraph::graph::{EdgeIndex, NodeIndex, UnGraph};
use serde::Serialize;
use vfnav_floorplan::{Building, BuildingParams, FloorPlan, Point, dist};

use crate::error::{Result, TopoError, finite};
use crate::heap::MinEntry;

/// Format tag of the JSON export.
pub const FORMAT: &str = "vfnav-topo/1";

/// How far [`TopoGraph::past_point`] stays from the far side of the room it leads into, metres
/// (the robot's radius, the wall's half thickness and room for an estimate that is off).
pub const PAST_CLEAR_M: f64 = 0.4;

/// A node: one room.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RoomNode {
    /// Room index in the building.
    pub id: usize,
    /// Floor area, m².
    pub area_m2: f64,
    /// Mean of the room's cell centres (may lie outside a non-convex room).
    pub centroid: Point,
    /// The room cell nearest the centroid (inside the room).
    pub anchor: Point,
    /// The plan's label for it, if any.
    pub label: Option<String>,
    /// Its doors that are edges (open, joining it to another room), plan door indices.
    pub doors: Vec<usize>,
    /// Geodesic distances (m) inside the room between those doors' centres (a door of three
    /// rooms: between its points of [`DoorEdge::center`] in this room, the nearer), row per door.
    pub door_distances_m: Vec<Vec<f64>>,
}

/// An edge: an open door between two rooms.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DoorEdge {
    /// Plan door index.
    pub id: usize,
    /// The point to pass: the door's centre; for a door of three rooms (a wide door drawn over
    /// a partition), the middle of the part of it between these two rooms.
    pub center: Point,
    /// Width of the opening (of that part of it), m.
    pub width_m: f64,
    /// The two rooms, smaller index first.
    pub rooms: [usize; 2],
}

/// A door sequence between two positions.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TopoPath {
    /// Room of the start (l2t).
    pub from_room: usize,
    /// Room of the goal (l2t).
    pub to_room: usize,
    /// The doors passed, in order (plan door indices).
    pub doors: Vec<usize>,
    /// The rooms visited: `from_room`, the room after each door, …, `to_room` (n + 1 entries).
    pub rooms: Vec<usize>,
    /// The points to pass them by, p_1 … p_n of Algorithm 1: each door's centre (for a door of
    /// three rooms, [`DoorEdge::center`] of the two rooms it is passed between).
    pub points: Vec<Point>,
    /// Length: start → p_1 → … → p_n → goal, each leg the geodesic inside its room.
    pub cost_m: f64,
}

/// Rooms and doors as a petgraph graph, with geodesic door-to-door distances.
#[derive(Clone, Debug)]
pub struct TopoGraph {
    building: Building,
    graph: UnGraph<RoomNode, DoorEdge>,
    /// Door graph for Dijkstra: a node per door edge (a door of three rooms has one per pair of
    /// rooms it joins), an edge per pair of them sharing a room (weight: the geodesic inside it,
    /// the room).
    door_graph: UnGraph<Port, (f64, usize)>,
    /// Per room: its nodes of the door graph.
    room_ports: Vec<Vec<NodeIndex>>,
    door_edge: HashMap<usize, EdgeIndex>,
    /// Per cell: which edge door it belongs to (door cells of open interior doors).
    door_of_cell: Vec<u32>,
    /// Per (plan door, room): the side of the door line (along the door's normal, `+1` or
    /// `−1`) the room's cells beside the door lie on; absent where they lie on both equally.
    door_side: HashMap<(usize, usize), f64>,
}

const NONE: u32 = u32::MAX;

/// Cells along a door a room must border from one side to face it ([`door_ports`]).
const FACING_CELLS: f64 = 3.0;

/// A way through a door from one room to another: the door, the two rooms, and the point to
/// pass (the door's centre, or for a door of three rooms the middle of the part between the two).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Port {
    door: usize,
    rooms: [usize; 2],
    point: Point,
}

/// Where a room meets a door: the side of the door line its cells lie on (the sum of the signs,
/// along the door's normal) and the stretch of the door they border (along the door from `a`).
#[derive(Clone, Copy, Debug)]
struct Reach {
    side: f64,
    lo: f64,
    hi: f64,
}

/// The ways through a door joining `rooms` (sorted, at least two): rooms on opposite sides of
/// the door line, each pair through the part of the door both border. A door of two rooms is
/// one way through its centre. A wide door drawn over a partition (a room on one side, two on
/// the other) joins the one to each of the two, through its own part, and not the two to each
/// other: the partition stands between them. When no pair qualifies, every pair through the
/// centre.
fn door_ports(
    door: usize,
    rooms: &[usize],
    reach: &HashMap<usize, Reach>,
    plan_door: &vfnav_floorplan::Door,
    link: &vfnav_floorplan::DoorLink,
    res: f64,
) -> Vec<(Port, f64)> {
    let all = || {
        let mut v = Vec::new();
        for (k, &a) in rooms.iter().enumerate() {
            for &b in &rooms[k + 1..] {
                v.push((Port { door, rooms: [a, b], point: link.center }, link.width_m));
            }
        }
        v
    };
    let (ax, ay) = (plan_door.b[0] - plan_door.a[0], plan_door.b[1] - plan_door.a[1]);
    let len = ax.hypot(ay);
    if rooms.len() == 2 || len < 1e-9 {
        return all();
    }
    let whole = Reach { side: 0.0, lo: 0.0, hi: len };
    // A room that borders the door from one side along a few cells at least faces it; one that
    // touches it only at an end (across a jamb) does not, and is joined through the centre.
    let side = |r: &Reach| {
        if r.side >= FACING_CELLS {
            1
        } else if r.side <= -FACING_CELLS {
            -1
        } else {
            0
        }
    };
    let mut v = Vec::new();
    for (k, &a) in rooms.iter().enumerate() {
        for &b in &rooms[k + 1..] {
            let (ra, rb) = (reach.get(&a).copied().unwrap_or(whole), reach.get(&b).copied().unwrap_or(whole));
            let (sa, sb) = (side(&ra), side(&rb));
            if sa * sb > 0 {
                continue;
            }
            if sa == 0 || sb == 0 {
                v.push((Port { door, rooms: [a, b], point: link.center }, link.width_m));
                continue;
            }
            let (lo, hi) = (ra.lo.max(rb.lo), ra.hi.min(rb.hi));
            let t = (0.5 * (lo + hi)).clamp(0.0, len);
            let point = [plan_door.a[0] + ax / len * t, plan_door.a[1] + ay / len * t];
            v.push((Port { door, rooms: [a, b], point }, (hi - lo + res).min(link.width_m).max(0.0)));
        }
    }
    if v.is_empty() { all() } else { v }
}

impl TopoGraph {
    /// Analyses `plan` on the default 0.1 m grid and builds its graph.
    pub fn from_plan(plan: FloorPlan) -> Result<Self> {
        Self::new(Building::new(plan, BuildingParams::default())?)
    }

    /// Builds the graph of an analysed building.
    pub fn new(building: Building) -> Result<Self> {
        let spec = *building.spec();
        let mut graph = UnGraph::new_undirected();
        for r in building.rooms() {
            graph.add_node(RoomNode {
                id: r.id,
                area_m2: r.area_m2,
                centroid: r.centroid,
                anchor: r.anchor,
                label: r.label().map(str::to_owned),
                doors: Vec::new(),
                door_distances_m: Vec::new(),
            });
        }
        // The rooms each open door touches: the two sides the building found, and any other
        // room whose cells border the door's cells (a wide door drawn past a closet).
        // Where each touches the door: its side of the door line and the stretch it borders.
        let plan_doors = &building.plan().doors;
        let mut reach: Vec<HashMap<usize, Reach>> = vec![HashMap::new(); building.doors().len()];
        for c in 0..spec.len() {
            if let Some(d) = building.raster().door_at(c) {
                let door = &plan_doors[d];
                let (ax, ay) = (door.b[0] - door.a[0], door.b[1] - door.a[1]);
                let len = ax.hypot(ay).max(1e-9);
                let (u, n) = ([ax / len, ay / len], [-ay / len, ax / len]);
                let pc = spec.center(c % spec.nx, c / spec.nx);
                let t = (pc[0] - door.a[0]) * u[0] + (pc[1] - door.a[1]) * u[1];
                for v in spec.neighbours4(c) {
                    if let Some(r) = building.room_of_cell(v) {
                        let pv = spec.center(v % spec.nx, v / spec.nx);
                        let off = (pv[0] - pc[0]) * n[0] + (pv[1] - pc[1]) * n[1];
                        let side = if off > 1e-9 {
                            1.0
                        } else if off < -1e-9 {
                            -1.0
                        } else {
                            0.0
                        };
                        let e = reach[d].entry(r).or_insert(Reach { side: 0.0, lo: t, hi: t });
                        e.side += side;
                        e.lo = e.lo.min(t);
                        e.hi = e.hi.max(t);
                    }
                }
            }
        }
        let mut door_of_cell = vec![NONE; spec.len()];
        let mut edges = Vec::new();
        let mut door_edge = HashMap::new();
        let mut ports = Vec::new();
        for link in building.doors() {
            if !link.open {
                continue;
            }
            let mut rooms: Vec<usize> = reach[link.door].keys().copied().collect();
            if let Some((a, b)) = link.rooms() {
                for r in [a, b] {
                    if !rooms.contains(&r) {
                        rooms.push(r);
                    }
                }
            }
            rooms.sort_unstable();
            if rooms.len() < 2 {
                continue;
            }
            edges.push(link.door);
            let mut joined = Vec::new();
            for (port, width_m) in
                door_ports(link.door, &rooms, &reach[link.door], &plan_doors[link.door], link, spec.res)
            {
                let [a, b] = port.rooms;
                let e = graph.add_edge(
                    NodeIndex::new(a),
                    NodeIndex::new(b),
                    DoorEdge { id: link.door, center: port.point, width_m, rooms: [a, b] },
                );
                door_edge.entry(link.door).or_insert(e);
                for r in [a, b] {
                    if !joined.contains(&r) {
                        joined.push(r);
                    }
                }
                ports.push(port);
            }
            joined.sort_unstable();
            for r in joined {
                graph[NodeIndex::new(r)].doors.push(link.door);
            }
        }
        for (c, slot) in door_of_cell.iter_mut().enumerate() {
            if let Some(d) = building.raster().door_at(c)
                && edges.contains(&d)
            {
                *slot = d as u32;
            }
        }
        let mut door_graph = UnGraph::new_undirected();
        let mut room_ports = vec![Vec::new(); graph.node_count()];
        for port in ports {
            let n = door_graph.add_node(port);
            for r in port.rooms {
                room_ports[r].push(n);
            }
        }
        let door_side = reach
            .iter()
            .enumerate()
            .flat_map(|(d, rooms)| {
                rooms
                    .iter()
                    .filter(|(_, r)| r.side != 0.0)
                    .map(move |(&room, r)| ((d, room), r.side.signum()))
            })
            .collect();
        let mut t = Self { building, graph, door_graph, room_ports, door_edge, door_of_cell, door_side };
        // Geodesics inside each room between its ways through doors.
        for r in 0..t.graph.node_count() {
            let nodes = t.room_ports[r].clone();
            let points: Vec<Point> = nodes.iter().map(|&n| t.door_graph[n].point).collect();
            let mut m = vec![vec![0.0; nodes.len()]; nodes.len()];
            for a in 0..nodes.len() {
                let field = t.room_field(r, points[a]);
                for b in a + 1..nodes.len() {
                    // Not joined inside the room on the grid (a raster pinch): straight line.
                    let d = t.field_at(&field, points[b]).unwrap_or_else(|| dist(points[a], points[b]));
                    m[a][b] = d;
                    m[b][a] = d;
                    t.door_graph.add_edge(nodes[a], nodes[b], (d, r));
                }
            }
            // Per door of the room (a door of three rooms can be two ways out of one room: the
            // nearer of them).
            let doors = t.graph[NodeIndex::new(r)].doors.clone();
            let door_of: Vec<usize> = nodes.iter().map(|&n| t.door_graph[n].door).collect();
            let mut dm = vec![vec![0.0; doors.len()]; doors.len()];
            for (i, &da) in doors.iter().enumerate() {
                for (j, &db) in doors.iter().enumerate() {
                    if da == db {
                        continue;
                    }
                    let mut best = f64::INFINITY;
                    for a in (0..nodes.len()).filter(|&a| door_of[a] == da) {
                        for b in (0..nodes.len()).filter(|&b| door_of[b] == db) {
                            best = best.min(m[a][b]);
                        }
                    }
                    dm[i][j] = best;
                }
            }
            t.graph[NodeIndex::new(r)].door_distances_m = dm;
        }
        Ok(t)
    }

    /// The analysed building.
    pub fn building(&self) -> &Building {
        &self.building
    }

    /// The petgraph graph (node index = room index).
    pub fn graph(&self) -> &UnGraph<RoomNode, DoorEdge> {
        &self.graph
    }

    /// The rooms.
    pub fn rooms(&self) -> impl Iterator<Item = &RoomNode> {
        self.graph.node_weights()
    }

    /// The door edges: one per pair of rooms a door joins, so a wide door over a partition is two
    /// edges, one to each room beyond the partition (each door once: [`Self::door_ids`]).
    pub fn doors(&self) -> impl Iterator<Item = &DoorEdge> {
        self.graph.edge_weights()
    }

    /// The plan doors of the graph, each once, in plan order.
    pub fn door_ids(&self) -> Vec<usize> {
        let mut ids: Vec<usize> = self.door_edge.keys().copied().collect();
        ids.sort_unstable();
        ids
    }

    /// Every room plan door `d` joins, sorted: two, or more for a wide door (empty for a door
    /// that is not in the graph).
    pub fn door_rooms(&self, d: usize) -> Vec<usize> {
        let mut rooms: Vec<usize> = self.doors().filter(|e| e.id == d).flat_map(|e| e.rooms).collect();
        rooms.sort_unstable();
        rooms.dedup();
        rooms
    }

    /// Cells a path inside room `r` may use: the room's cells and the cells of its edge doors.
    fn allowed(&self, r: usize, c: usize) -> bool {
        if self.building.room_of_cell(c) == Some(r) {
            return true;
        }
        let d = self.door_of_cell[c];
        d != NONE && self.graph[NodeIndex::new(r)].doors.contains(&(d as usize))
    }

    /// Geodesic distance (m) from `p` to every cell, moving inside room `r` (8-connected, no
    /// corner cutting). Cells within 0.3 m of `p` seed the search when `p`'s own cell is not
    /// allowed (a point in a wall or doorway edge).
    fn room_field(&self, r: usize, p: Point) -> Vec<f64> {
        let spec = self.building.spec();
        let mut d = vec![f64::INFINITY; spec.len()];
        let mut heap = BinaryHeap::new();
        let seed_r = (0.3 / spec.res).ceil() as i64;
        let fi = ((p[0] - spec.x0) / spec.res).floor() as i64;
        let fj = ((p[1] - spec.y0) / spec.res).floor() as i64;
        let own = spec.locate(p).map(|(i, j)| spec.index(i, j)).filter(|&c| self.allowed(r, c));
        let rr = if own.is_some() { 0 } else { seed_r };
        for dj in -rr..=rr {
            for di in -rr..=rr {
                let (i, j) = (fi + di, fj + dj);
                if i < 0 || j < 0 || i as usize >= spec.nx || j as usize >= spec.ny {
                    continue;
                }
                let c = spec.index(i as usize, j as usize);
                if self.allowed(r, c) {
                    let e = dist(spec.center(i as usize, j as usize), p);
                    if e < d[c] {
                        d[c] = e;
                        heap.push(MinEntry { key: e, cell: c });
                    }
                }
            }
        }
        let (nx, ny) = (spec.nx as i64, spec.ny as i64);
        while let Some(MinEntry { key: du, cell: u }) = heap.pop() {
            if du > d[u] {
                continue;
            }
            let (ui, uj) = ((u % spec.nx) as i64, (u / spec.nx) as i64);
            for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)] {
                let (vi, vj) = (ui + di, uj + dj);
                if vi < 0 || vj < 0 || vi >= nx || vj >= ny {
                    continue;
                }
                let v = (vj * nx + vi) as usize;
                if !self.allowed(r, v) {
                    continue;
                }
                let diag = di != 0 && dj != 0;
                if diag
                    && !(self.allowed(r, (uj * nx + vi) as usize) && self.allowed(r, (vj * nx + ui) as usize))
                {
                    continue;
                }
                let nd = du + if diag { spec.res * std::f64::consts::SQRT_2 } else { spec.res };
                if nd < d[v] {
                    d[v] = nd;
                    heap.push(MinEntry { key: nd, cell: v });
                }
            }
        }
        d
    }

    /// The field's value at `p`: its cell's, or the best over cells within 0.2 m plus the offset.
    fn field_at(&self, field: &[f64], p: Point) -> Option<f64> {
        let spec = self.building.spec();
        let rr = (0.2 / spec.res).ceil() as i64;
        let fi = ((p[0] - spec.x0) / spec.res).floor() as i64;
        let fj = ((p[1] - spec.y0) / spec.res).floor() as i64;
        let mut best = f64::INFINITY;
        for dj in -rr..=rr {
            for di in -rr..=rr {
                let (i, j) = (fi + di, fj + dj);
                if i < 0 || j < 0 || i as usize >= spec.nx || j as usize >= spec.ny {
                    continue;
                }
                let (i, j) = (i as usize, j as usize);
                let v = field[spec.index(i, j)];
                if v.is_finite() {
                    let off = dist(spec.center(i, j), p);
                    if off <= 0.2 + 1e-9 {
                        best = best.min(v + off);
                    }
                }
            }
        }
        best.is_finite().then_some(best)
    }

    /// l2t of Algorithm 1: the room of a position. Inside a room: that room. In a doorway (a
    /// passable door cell): the room reached first through free space. In a wall or just outside
    /// (an estimate can be): the room of the nearest room cell within 2 m. Else an error.
    pub fn l2t(&self, p: Point) -> Result<usize> {
        finite("position", p)?;
        let b = &self.building;
        if let Some(r) = b.room_at(p) {
            return Ok(r);
        }
        let spec = b.spec();
        if let Some((i, j)) = spec.locate(p) {
            let c = spec.index(i, j);
            if b.passable()[c] {
                // Breadth-first through passable cells, nearest centre first.
                let mut seen = HashMap::new();
                let mut heap = BinaryHeap::new();
                heap.push(MinEntry { key: dist(spec.center(i, j), p), cell: c });
                seen.insert(c, 0.0);
                while let Some(MinEntry { key: du, cell: u }) = heap.pop() {
                    if let Some(r) = b.room_of_cell(u) {
                        return Ok(r);
                    }
                    if du > 2.0 {
                        break;
                    }
                    for v in spec.neighbours4(u) {
                        if b.passable()[v] && !seen.contains_key(&v) {
                            seen.insert(v, du + spec.res);
                            heap.push(MinEntry { key: du + spec.res, cell: v });
                        }
                    }
                }
            }
        }
        b.room_near(p, 2.0).ok_or(TopoError::NoRoom { what: "position", x: p[0], y: p[1] })
    }

    /// The shortest door sequence from `from` to `to` (Dijkstra over doors, edge weights the
    /// geodesic between door centres inside the shared room; the start and goal legs likewise).
    pub fn door_path(&self, from: Point, to: Point) -> Result<TopoPath> {
        self.door_path_avoiding(from, to, &[])
    }

    /// As [`TopoGraph::door_path`], but through none of the doors in `shut` (plan door indices:
    /// doors the plan marks open that were found closed). [`TopoError::Unreachable`] when no
    /// other way exists.
    pub fn door_path_avoiding(&self, from: Point, to: Point, shut: &[usize]) -> Result<TopoPath> {
        finite("start", from)?;
        finite("goal", to)?;
        let (rf, rt) = (self.l2t(from)?, self.l2t(to)?);
        if rf == rt {
            let f = self.room_field(rf, from);
            let cost = self.field_at(&f, to).unwrap_or_else(|| dist(from, to));
            let rooms = vec![rf];
            return Ok(TopoPath {
                from_room: rf,
                to_room: rt,
                doors: vec![],
                rooms,
                points: vec![],
                cost_m: cost,
            });
        }
        let mut g = self.door_graph.clone();
        if !shut.is_empty() {
            g.retain_edges(|g, e| {
                g.edge_endpoints(e)
                    .is_some_and(|(a, b)| !shut.contains(&g[a].door) && !shut.contains(&g[b].door))
            });
        }
        let end = |point| Port { door: usize::MAX, rooms: [usize::MAX; 2], point };
        let s = g.add_node(end(from));
        let t = g.add_node(end(to));
        let ff = self.room_field(rf, from);
        for &n in self.room_ports[rf].iter().filter(|&&n| !shut.contains(&self.door_graph[n].door)) {
            let c = self.door_graph[n].point;
            let w = self.field_at(&ff, c).unwrap_or_else(|| dist(from, c));
            g.add_edge(s, n, (w, rf));
        }
        let ft = self.room_field(rt, to);
        for &n in self.room_ports[rt].iter().filter(|&&n| !shut.contains(&self.door_graph[n].door)) {
            let c = self.door_graph[n].point;
            let w = self.field_at(&ft, c).unwrap_or_else(|| dist(to, c));
            g.add_edge(n, t, (w, rt));
        }
        let (cost, nodes) = petgraph::algo::astar(&g, s, |n| n == t, |e| e.weight().0, |_| 0.0)
            .ok_or(TopoError::Unreachable { from: rf, to: rt })?;
        // The room of each leg: the cheapest edge between consecutive nodes (the one taken).
        let leg_room = |a: NodeIndex, b: NodeIndex| {
            g.edges_connecting(a, b)
                .map(|e| *e.weight())
                .min_by(|x, y| x.0.total_cmp(&y.0))
                .map_or(rt, |w| w.1)
        };
        let doors: Vec<usize> = nodes[1..nodes.len() - 1].iter().map(|&n| g[n].door).collect();
        let points = nodes[1..nodes.len() - 1].iter().map(|&n| g[n].point).collect();
        let rooms: Vec<usize> = nodes.windows(2).map(|w| leg_room(w[0], w[1])).collect();
        Ok(TopoPath { from_room: rf, to_room: rt, doors, rooms, points, cost_m: cost })
    }

    /// The edge of plan door `d`, if it is an edge (a door of three rooms: the first of its
    /// edges; [`Self::doors`] has them all).
    pub fn edge(&self, d: usize) -> Option<&DoorEdge> {
        self.door_edge.get(&d).map(|&e| &self.graph[e])
    }

    /// The point `push_m` past `c` (a point of door `d`'s line: a path's point of it, the
    /// door's centre for a door of two rooms), along the door's normal, on the side of `room`:
    /// the side its cells beside the door lie on (a room's anchor can lie across the door's
    /// line, in an L-shaped room or a hall wrapped round the one the door leads from; the anchor
    /// decides only where the room does not border the door from one side). It stays
    /// [`PAST_CLEAR_M`] short of the room's far side along the normal, or half way across a room
    /// shallower than twice that (a hall, a cupboard): a point beyond it would lie in the wall
    /// or the room behind.
    pub fn past_point(&self, d: usize, c: Point, room: usize, push_m: f64) -> Point {
        let door = &self.building.plan().doors[d];
        let (dx, dy) = (door.b[0] - door.a[0], door.b[1] - door.a[1]);
        let len = dx.hypot(dy);
        if len < 1e-9 || !push_m.is_finite() || push_m <= 0.0 {
            return c;
        }
        let n = [-dy / len, dx / len];
        let side = self.door_side.get(&(d, room)).copied().unwrap_or_else(|| {
            let a = self.graph[NodeIndex::new(room)].anchor;
            if (a[0] - c[0]) * n[0] + (a[1] - c[1]) * n[1] >= 0.0 { 1.0 } else { -1.0 }
        });
        let at = |t: f64| [c[0] + side * t * n[0], c[1] + side * t * n[1]];
        // The room's depth along the normal: from the first point in it to the first past it
        // (the door line's own cells may belong to neither room).
        let spec = self.building.spec();
        let step = spec.res.max(0.01);
        // No room is deeper than the plan's extent: a huge push scans no further.
        let scan = (push_m + PAST_CLEAR_M).min((spec.nx + spec.ny) as f64 * spec.res);
        let (mut entered, mut depth) = (false, None);
        let mut t = 0.0;
        while t <= scan {
            let inside = self.building.room_at(at(t)) == Some(room);
            if inside {
                entered = true;
            } else if entered {
                depth = Some(t);
                break;
            }
            t += step;
        }
        let push = depth.map_or(push_m, |depth| push_m.min((depth - PAST_CLEAR_M).max(0.5 * depth)));
        at(push)
    }

    /// Connected pieces of the room graph (sets of room indices), largest first.
    pub fn components(&self) -> Vec<Vec<usize>> {
        let n = self.graph.node_count();
        let mut comp = vec![usize::MAX; n];
        let mut out: Vec<Vec<usize>> = Vec::new();
        for s in 0..n {
            if comp[s] != usize::MAX {
                continue;
            }
            let k = out.len();
            let mut stack = vec![s];
            comp[s] = k;
            let mut members = vec![];
            while let Some(u) = stack.pop() {
                members.push(u);
                for v in self.graph.neighbors(NodeIndex::new(u)) {
                    if comp[v.index()] == usize::MAX {
                        comp[v.index()] = k;
                        stack.push(v.index());
                    }
                }
            }
            members.sort_unstable();
            out.push(members);
        }
        out.sort_by_key(|c| std::cmp::Reverse(c.len()));
        out
    }

    /// The JSON export (`vfnav-topo/1`, see `docs/FORMATS.md`).
    pub fn to_json(&self) -> String {
        let doc = serde_json::json!({
            "format": FORMAT,
            "plan": self.building.plan().name,
            "rooms": self.rooms().collect::<Vec<_>>(),
            "doors": self.doors().collect::<Vec<_>>(),
        });
        serde_json::to_string_pretty(&doc).unwrap_or_default()
    }

    /// Writes [`TopoGraph::to_json`] to `path`.
    pub fn write_json(&self, path: &Path) -> Result<()> {
        std::fs::write(path, self.to_json() + "\n")
            .map_err(|e| TopoError::Io { path: path.to_path_buf(), message: e.to_string() })
    }
}
