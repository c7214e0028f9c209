//! OpenStreetMap indoor mapping (`.osm` XML) to `vfnav-floorplan/1`, in both schemes public
//! buildings are mapped with:
//!
//! - **Simple Indoor Tagging**: closed ways or multipolygons tagged `indoor=room|corridor|area`
//!   with `level=*` are spaces; nodes tagged `door=*` or `entrance=*` (not `no`) are doors; ways
//!   tagged `indoor=wall` are walls.
//! - **IndoorOSM**: closed ways tagged `buildingpart=*` (room, corridor, hall, verticalpassage, …),
//!   members of a `type=level` relation whose `level=*` gives their level; nodes tagged
//!   `door=yes` on their outlines are doors (`width=*` their width), `window=yes` windows.
//!
//! Rooms and vertical passages are walled; corridors, halls and areas are open, so two of them
//! sharing an edge are joined by an opening. A space's label is its `name`, else `ref`, else its
//! kind. Levels: `level=0;1` and `level=-1-2` put a space on several levels; `level` picks one
//! (the same text or number); without it, the level with the most spaces is imported and a warning
//! lists the others.
//!
//! Coordinates: latitude and longitude to local metres (x east, y north) by an equirectangular
//! projection about the mean of the level's nodes (under 1 mm of error across a building), moved so
//! that the plan starts at (0, 0); nothing is mirrored.

use std::collections::{BTreeMap, HashMap};

use roxmltree::Node;
use vfnav_floorplan::{Point, Wall};

use crate::error::{ImportError, Result};
use crate::outline::{self, Hint, HintAt, OutlineParams, Outlined, Space};
use crate::xml::{self, attr, children, local};

/// The most nodes, ways and relations an OSM file may hold, together.
pub const MAX_ELEMENTS: usize = 2_000_000;
/// The mean Earth radius, metres.
const EARTH_RADIUS_M: f64 = 6_371_008.8;

/// Knobs of [`import_osm`].
#[derive(Clone, Debug, PartialEq, Default)]
pub struct OsmParams {
    /// The plan's name.
    pub name: String,
    /// The level to import, as tagged (`0`, `-1`, `2`); needed when the file has several.
    pub level: Option<String>,
    /// The outline merger's knobs.
    pub outline: OutlineParams,
}

/// The tagging scheme a file uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scheme {
    /// `indoor=*` with `level=*`.
    SimpleIndoorTagging,
    /// `buildingpart=*` in `type=level` relations.
    IndoorOsm,
}

/// One level of the file.
#[derive(Clone, Debug, PartialEq)]
pub struct Level {
    /// The level as tagged.
    pub value: String,
    /// Spaces on it.
    pub spaces: usize,
}

/// What [`import_osm`] made.
#[derive(Clone, Debug)]
pub struct OsmImport {
    /// The plan and what was skipped.
    pub outlined: Outlined,
    /// The scheme found.
    pub scheme: Scheme,
    /// Every level of the file.
    pub levels: Vec<Level>,
    /// The level imported (empty when the file tags none).
    pub level: String,
    /// Latitude and longitude of the projection's centre, degrees.
    pub centre_lat_lon: [f64; 2],
    /// Door nodes read for the level (before the two sides of a door were made one).
    pub door_nodes: usize,
}

type Tags<'a> = HashMap<&'a str, &'a str>;

fn tags<'a>(n: Node<'a, '_>) -> Tags<'a> {
    children(n, "tag").filter_map(|t| Some((attr(&t, "k")?, attr(&t, "v")?))).collect()
}

struct OsmNode<'a> {
    lat: f64,
    lon: f64,
    tags: Tags<'a>,
}

struct OsmWay<'a> {
    id: i64,
    nodes: Vec<i64>,
    tags: Tags<'a>,
}

struct Member<'a> {
    kind: &'a str,
    id: i64,
    role: &'a str,
}

struct OsmRelation<'a> {
    id: i64,
    members: Vec<Member<'a>>,
    tags: Tags<'a>,
}

fn id_of(n: &Node<'_, '_>, what: &str) -> Result<i64> {
    attr(n, "id")
        .and_then(|s| s.trim().parse::<i64>().ok())
        .ok_or_else(|| ImportError::element(format!("{what} at line {}", line(n)), "has no numeric id"))
}

fn line(n: &Node<'_, '_>) -> u32 {
    n.document().text_pos_at(n.range().start).row
}

/// The levels a `level=*` value names: `0`, `0;1`, `-1-2` (a range of whole levels), `1.5`.
pub(crate) fn levels_in(value: &str) -> Vec<String> {
    let mut out = Vec::new();
    for part in value.split(';').map(str::trim).filter(|s| !s.is_empty()) {
        // A range "a-b": the '-' that is not a sign.
        let split =
            part.char_indices().skip(1).find(|&(i, c)| c == '-' && !part[..i].ends_with('-')).map(|(i, _)| i);
        if let Some(i) = split
            && let (Ok(a), Ok(b)) = (part[..i].trim().parse::<i64>(), part[i + 1..].trim().parse::<i64>())
            && a <= b
            && b - a <= 200
        {
            out.extend((a..=b).map(|l| l.to_string()));
            continue;
        }
        out.push(part.to_string());
    }
    out
}

/// Whether two level texts name the same level (`0` and `0.0` do).
fn same_level(a: &str, b: &str) -> bool {
    match (a.parse::<f64>(), b.parse::<f64>()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// A width tag in metres: `0.9`, `0.9 m`, `90 cm`, `900 mm`.
fn width_m(v: &str) -> Option<f64> {
    width_m_any(v).filter(|w| (0.2..=10.0).contains(w))
}

/// A length in metres, `cm` or `mm`; any finite value.
fn width_m_any(v: &str) -> Option<f64> {
    let v = v.trim();
    let (num, scale) = if let Some(s) = v.strip_suffix("cm") {
        (s, 0.01)
    } else if let Some(s) = v.strip_suffix("mm") {
        (s, 0.001)
    } else if let Some(s) = v.strip_suffix('m') {
        (s, 1.0)
    } else {
        (v, 1.0)
    };
    num.trim().parse::<f64>().ok().map(|w| w * scale).filter(|w| w.is_finite())
}

/// Joins ways (node id lists) into closed rings; the ones that do not close are returned apart.
fn stitch(mut parts: Vec<Vec<i64>>) -> (Vec<Vec<i64>>, usize) {
    let mut rings = Vec::new();
    let mut open = 0;
    while let Some(mut cur) = parts.pop() {
        loop {
            if cur.len() > 2 && cur.first() == cur.last() {
                rings.push(cur);
                break;
            }
            let end = *cur.last().unwrap_or(&0);
            let Some(k) = parts.iter().position(|p| p.first() == Some(&end) || p.last() == Some(&end)) else {
                open += 1;
                break;
            };
            let mut next = parts.swap_remove(k);
            if next.first() != Some(&end) {
                next.reverse();
            }
            cur.extend_from_slice(&next[1..]);
        }
    }
    (rings, open)
}

/// A space before projection: rings of node ids.
struct RawSpace {
    outer: Vec<Vec<i64>>,
    inner: Vec<Vec<i64>>,
    label: String,
    open: bool,
    levels: Vec<String>,
    source: String,
    /// Its `height` tag (floor to ceiling), metres.
    height_m: Option<f64>,
}

/// A `height` tag in metres (`2.6`, `2.6 m`, `260 cm`): a plausible ceiling or nothing.
fn height_m(v: &str) -> Option<f64> {
    let (lo, hi) = vfnav_floorplan::CEILING_RANGE_M;
    width_m_any(v).filter(|h| (lo..=hi).contains(h))
}

fn label_of(t: &Tags<'_>, kind: &str) -> String {
    t.get("name")
        .or_else(|| t.get("ref"))
        .or_else(|| t.get("buildingpart:name"))
        .map_or(kind, |v| v)
        .to_string()
}

/// Imports one level of an OSM XML file.
pub fn import_osm(text: &str, params: &OsmParams) -> Result<OsmImport> {
    let doc = xml::parse_format(text, "osm", "OpenStreetMap XML")?;
    let root = doc.root_element();
    let mut nodes: HashMap<i64, OsmNode<'_>> = HashMap::new();
    let mut ways: Vec<OsmWay<'_>> = Vec::new();
    let mut relations: Vec<OsmRelation<'_>> = Vec::new();
    for (count, n) in root.children().filter(|c| c.is_element()).enumerate() {
        if count >= MAX_ELEMENTS {
            return Err(ImportError::TooLarge { what: "OSM elements".into(), limit: MAX_ELEMENTS });
        }
        match local(&n) {
            "node" => {
                let id = id_of(&n, "node")?;
                let coord = |k: &str, lim: f64| {
                    attr(&n, k)
                        .and_then(|s| s.trim().parse::<f64>().ok())
                        .filter(|v| v.is_finite() && v.abs() <= lim)
                };
                let (Some(lat), Some(lon)) = (coord("lat", 90.0), coord("lon", 180.0)) else {
                    return Err(ImportError::element(format!("node {id}"), "has no valid lat and lon"));
                };
                nodes.insert(id, OsmNode { lat, lon, tags: tags(n) });
            }
            "way" => {
                let id = id_of(&n, "way")?;
                let refs = children(n, "nd")
                    .map(|c| attr(&c, "ref").and_then(|s| s.trim().parse::<i64>().ok()))
                    .collect::<Option<Vec<i64>>>()
                    .ok_or_else(|| {
                        ImportError::element(format!("way {id}"), "has a <nd> without a numeric ref")
                    })?;
                ways.push(OsmWay { id, nodes: refs, tags: tags(n) });
            }
            "relation" => {
                let id = id_of(&n, "relation")?;
                let members = children(n, "member")
                    .map(|m| {
                        Some(Member {
                            kind: attr(&m, "type")?,
                            id: attr(&m, "ref")?.trim().parse().ok()?,
                            role: attr(&m, "role").unwrap_or(""),
                        })
                    })
                    .collect::<Option<Vec<_>>>()
                    .ok_or_else(|| {
                        ImportError::element(
                            format!("relation {id}"),
                            "has a <member> without type or numeric ref",
                        )
                    })?;
                relations.push(OsmRelation { id, members, tags: tags(n) });
            }
            _ => {}
        }
    }
    let way_index: HashMap<i64, usize> = ways.iter().enumerate().map(|(i, w)| (w.id, i)).collect();

    // Levels from IndoorOSM level relations.
    let mut level_of_way: HashMap<i64, Vec<String>> = HashMap::new();
    let mut level_of_node: HashMap<i64, Vec<String>> = HashMap::new();
    let mut part_member: std::collections::HashSet<i64> = std::collections::HashSet::new();
    for r in relations.iter().filter(|r| r.tags.get("type") == Some(&"level")) {
        let lv = r.tags.get("level").map(|v| levels_in(v)).unwrap_or_default();
        for m in &r.members {
            match m.kind {
                "way" => {
                    level_of_way.entry(m.id).or_default().extend(lv.iter().cloned());
                    if m.role == "buildingpart" {
                        part_member.insert(m.id);
                    }
                }
                "node" => level_of_node.entry(m.id).or_default().extend(lv.iter().cloned()),
                _ => {}
            }
        }
    }

    let mut raw: Vec<RawSpace> = Vec::new();
    let mut scheme = None;
    let mut warnings = Vec::new();
    for w in &ways {
        let (kind, open, sch) = if let Some(&v) = w.tags.get("indoor") {
            match v {
                "room" => ("room", false, Scheme::SimpleIndoorTagging),
                "corridor" | "area" => (v, true, Scheme::SimpleIndoorTagging),
                _ => continue,
            }
        } else if let Some(&v) = w.tags.get("buildingpart") {
            (v, matches!(v, "corridor" | "hall"), Scheme::IndoorOsm)
        } else if part_member.contains(&w.id) {
            ("room", false, Scheme::IndoorOsm)
        } else {
            continue;
        };
        scheme.get_or_insert(sch);
        if w.nodes.len() < 4 || w.nodes.first() != w.nodes.last() {
            warnings.push(format!("way {}: tagged as a space ({kind}) but not a closed way; skipped", w.id));
            continue;
        }
        let mut levels = w.tags.get("level").map(|v| levels_in(v)).unwrap_or_default();
        if levels.is_empty() {
            levels = level_of_way.get(&w.id).cloned().unwrap_or_default();
        }
        raw.push(RawSpace {
            outer: vec![w.nodes.clone()],
            inner: vec![],
            label: label_of(&w.tags, kind),
            open,
            levels,
            source: format!("way {}", w.id),
            height_m: w.tags.get("height").and_then(|v| height_m(v)),
        });
    }
    for r in relations.iter().filter(|r| r.tags.get("type") == Some(&"multipolygon")) {
        let Some(&v) = r.tags.get("indoor") else {
            continue;
        };
        let open = match v {
            "room" => false,
            "corridor" | "area" => true,
            _ => continue,
        };
        scheme.get_or_insert(Scheme::SimpleIndoorTagging);
        let part = |role: &str| -> Vec<Vec<i64>> {
            r.members
                .iter()
                .filter(|m| m.kind == "way" && (m.role == role || (role == "outer" && m.role.is_empty())))
                .filter_map(|m| way_index.get(&m.id).map(|&k| ways[k].nodes.clone()))
                .collect()
        };
        let (outer, open_outer) = stitch(part("outer"));
        let (inner, _) = stitch(part("inner"));
        if outer.is_empty() || open_outer > 0 {
            warnings.push(format!("relation {}: its outer ways do not close into a ring; skipped", r.id));
            continue;
        }
        raw.push(RawSpace {
            outer,
            inner,
            label: label_of(&r.tags, v),
            open,
            levels: r.tags.get("level").map(|v| levels_in(v)).unwrap_or_default(),
            source: format!("relation {}", r.id),
            height_m: r.tags.get("height").and_then(|v| height_m(v)),
        });
    }
    let scheme = scheme.ok_or_else(|| {
        ImportError::Empty(
            "no indoor space in the file: neither indoor=room|corridor|area nor buildingpart=* closed ways"
                .into(),
        )
    })?;

    // Levels and the choice.
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for s in &raw {
        for l in &s.levels {
            *counts.entry(l.clone()).or_default() += 1;
        }
    }
    let mut levels: Vec<Level> = counts.into_iter().map(|(value, spaces)| Level { value, spaces }).collect();
    levels.sort_by(|a, b| match (a.value.parse::<f64>(), b.value.parse::<f64>()) {
        (Ok(x), Ok(y)) => x.total_cmp(&y),
        _ => a.value.cmp(&b.value),
    });
    let list =
        || levels.iter().map(|l| format!("{} ({} spaces)", l.value, l.spaces)).collect::<Vec<_>>().join(", ");
    let level = match (&params.level, levels.len()) {
        (Some(l), _) => {
            if !levels.iter().any(|x| same_level(&x.value, l)) {
                return Err(ImportError::Choice(format!(
                    "there is no level {l}; the file has levels {}",
                    list()
                )));
            }
            l.clone()
        }
        (None, 0) => String::new(),
        (None, 1) => levels[0].value.clone(),
        (None, n) => {
            // The level with the most spaces (the lowest of equals), said aloud.
            let most = levels.iter().map(|l| l.spaces).max().unwrap_or(0);
            let pick = levels.iter().find(|l| l.spaces == most).map(|l| l.value.clone()).unwrap_or_default();
            warnings.push(format!(
                "the file has {n} levels: {}; level {pick}, the one with the most spaces, was imported (choose with --level L)",
                list()
            ));
            pick
        }
    };
    let on_level = |ls: &[String]| level.is_empty() || ls.iter().any(|l| same_level(l, &level));
    let untagged = raw.iter().filter(|s| s.levels.is_empty()).count();
    if !level.is_empty() && untagged > 0 {
        warnings.push(format!("{untagged} spaces carry no level and were left out"));
    }
    let chosen: Vec<&RawSpace> = raw
        .iter()
        .filter(|s| if level.is_empty() { true } else { !s.levels.is_empty() && on_level(&s.levels) })
        .collect();

    // Projection about the mean of the level's nodes.
    let used_ids: Vec<i64> =
        chosen.iter().flat_map(|s| s.outer.iter().chain(s.inner.iter()).flatten().copied()).collect();
    let mut missing = None;
    let (mut slat, mut slon, mut k) = (0.0, 0.0, 0usize);
    for id in &used_ids {
        match nodes.get(id) {
            Some(n) => {
                slat += n.lat;
                slon += n.lon;
                k += 1;
            }
            None => missing = Some(*id),
        }
    }
    if let Some(id) = missing {
        let owner = chosen.iter().find(|s| s.outer.iter().chain(s.inner.iter()).flatten().any(|&x| x == id));
        return Err(ImportError::element(
            owner.map_or_else(|| "a space".to_string(), |s| s.source.clone()),
            format!("refers to node {id}, which is not in the file"),
        ));
    }
    if k == 0 {
        return Err(ImportError::Empty(format!("no space on level {level}")));
    }
    let (lat0, lon0) = (slat / k as f64, slon / k as f64);
    let coslat = lat0.to_radians().cos();
    let project = |n: &OsmNode<'_>| -> Point {
        [EARTH_RADIUS_M * coslat * (n.lon - lon0).to_radians(), EARTH_RADIUS_M * (n.lat - lat0).to_radians()]
    };
    let ring =
        |ids: &Vec<i64>| -> Vec<Point> { ids.iter().filter_map(|id| nodes.get(id)).map(&project).collect() };
    let spaces: Vec<Space> = chosen
        .iter()
        .map(|s| Space {
            outer: s.outer.iter().map(ring).collect(),
            holes: s.inner.iter().map(ring).collect(),
            label: s.label.clone(),
            open: s.open,
            source: s.source.clone(),
        })
        .collect();

    // Doors and windows: nodes on the level's outlines, or tagged with the level.
    let mut spaces_of_node: HashMap<i64, Vec<usize>> = HashMap::new();
    for (si, s) in chosen.iter().enumerate() {
        for id in s.outer.iter().chain(s.inner.iter()).flatten() {
            let v = spaces_of_node.entry(*id).or_default();
            if !v.contains(&si) {
                v.push(si);
            }
        }
    }
    let mut node_ids: Vec<i64> = nodes.keys().copied().collect();
    node_ids.sort_unstable();
    let (mut doors, mut windows) = (Vec::new(), Vec::new());
    for id in node_ids {
        let n = &nodes[&id];
        let is = |k: &str| n.tags.get(k).is_some_and(|v| *v != "no");
        let (door, window) = (is("door") || is("entrance"), is("window"));
        if !door && !window {
            continue;
        }
        let on = spaces_of_node.get(&id).cloned().unwrap_or_default();
        let mut node_levels = n.tags.get("level").map(|v| levels_in(v)).unwrap_or_default();
        if node_levels.is_empty() {
            node_levels = level_of_node.get(&id).cloned().unwrap_or_default();
        }
        let here = if node_levels.is_empty() { !on.is_empty() } else { on_level(&node_levels) };
        if !here {
            continue;
        }
        let width = match n.tags.get("width") {
            Some(v) => {
                let w = width_m(v);
                if w.is_none() {
                    warnings
                        .push(format!("node {id}: width={v} is not a width in metres; the default is used"));
                }
                w
            }
            None => None,
        };
        let hint =
            Hint { at: HintAt::Point(project(n)), width_m: width, spaces: on, source: format!("node {id}") };
        if door {
            doors.push(hint);
        } else {
            windows.push(hint);
        }
    }
    let door_nodes = doors.len();

    let mut outlined = outline::build(&params.name, &spaces, &doors, &windows, &params.outline)?;
    // `indoor=wall` ways of the level.
    for w in ways.iter().filter(|w| w.tags.get("indoor") == Some(&"wall")) {
        let ls = w.tags.get("level").map(|v| levels_in(v)).unwrap_or_default();
        if !on_level(&ls) || (ls.is_empty() && !level.is_empty()) {
            continue;
        }
        let t = w.tags.get("width").and_then(|v| width_m(v)).unwrap_or(params.outline.thickness_m).max(0.02);
        let pts: Vec<Point> = w.nodes.iter().filter_map(|id| nodes.get(id)).map(&project).collect();
        for p in pts.windows(2) {
            if vfnav_floorplan::dist(p[0], p[1]) > 1e-3 {
                let m = |q: Point| [q[0] - outlined.origin[0], q[1] - outlined.origin[1]];
                outlined.plan.walls.push(Wall { a: m(p[0]), b: m(p[1]), thickness: t });
            }
        }
    }
    // The ceiling: the median `height` of the level's rooms (corridors and halls are often
    // taller), else of all its spaces, when any carries one.
    let heights = |rooms_only: bool| -> Vec<f64> {
        let mut h: Vec<f64> =
            chosen.iter().filter(|s| !rooms_only || !s.open).filter_map(|s| s.height_m).collect();
        h.sort_by(f64::total_cmp);
        h
    };
    let mut h = heights(true);
    if h.is_empty() {
        h = heights(false);
    }
    outlined.plan.ceiling_m = h.get(h.len() / 2).copied();
    outlined.plan.validate()?;
    warnings.append(&mut outlined.warnings);
    outlined.warnings = warnings;
    Ok(OsmImport { outlined, scheme, levels, level, centre_lat_lon: [lat0, lon0], door_nodes })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_values() {
        assert_eq!(levels_in("0"), ["0"]);
        assert_eq!(levels_in("0;1"), ["0", "1"]);
        assert_eq!(levels_in("-1-2"), ["-1", "0", "1", "2"]);
        assert_eq!(levels_in("-4--2"), ["-4", "-3", "-2"]);
        assert_eq!(levels_in("-1"), ["-1"]);
        assert_eq!(levels_in("1.5"), ["1.5"]);
        assert!(same_level("0", "0.0") && !same_level("0", "1"));
    }

    #[test]
    fn widths() {
        assert_eq!(width_m("0.9"), Some(0.9));
        assert_eq!(width_m("90 cm"), Some(0.9));
        assert_eq!(width_m("1.2 m"), Some(1.2));
        assert_eq!(width_m("wide"), None);
        assert_eq!(width_m("1e9"), None);
    }

    #[test]
    fn rings_are_stitched_from_pieces() {
        let (rings, open) = stitch(vec![vec![1, 2, 3], vec![5, 4, 3], vec![5, 1]]);
        assert_eq!((rings.len(), open), (1, 0));
        assert_eq!(rings[0].len(), 6);
        let (rings, open) = stitch(vec![vec![1, 2, 3], vec![7, 8]]);
        assert_eq!((rings.len(), open), (0, 2));
    }
}
