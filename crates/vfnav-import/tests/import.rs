//! The importers on real and made-up files, each checked against a count made independently of
//! the importer (plain text scanning of the source), then against the plan's own analysis and the
//! topological graph; and a mutation sweep over every importer (no panic, one-line refusals).

use std::collections::BTreeSet;

use vfnav_floorplan::FloorPlan;
use vfnav_import::{
    ImportError, IndoorGmlParams, OsmParams, ZindParams, check, import_indoorgml, import_osm, import_zind,
};
use vfnav_topo::TopoGraph;

const FJK: &str = include_str!("data/FJK-Haus_IndoorGML_withEXR-corrected.gml");
const SIT: &str = include_str!("data/sit-two-levels.osm");
const IOSM: &str = include_str!("data/indoorosm-two-levels.osm");

/// Cells of the FJK house by floor height and the rooms each transition joins, read from the
/// text with plain string scanning (no XML parser, none of the importer's code).
struct FjkCount {
    /// Storeys, lowest first: the cell ids whose lowest z is that storey's floor.
    storeys: Vec<BTreeSet<String>>,
    /// Unordered pairs of cell ids joined by a transition.
    pairs: BTreeSet<(String, String)>,
}

fn between<'a>(s: &'a str, a: &str, b: &str) -> Option<&'a str> {
    let i = s.find(a)? + a.len();
    let j = s[i..].find(b)? + i;
    Some(&s[i..j])
}

fn fjk_count() -> FjkCount {
    let mut cells: Vec<(String, f64, String)> = Vec::new(); // (cell id, lowest z, state id)
    for chunk in FJK.split("<CellSpace ").skip(1) {
        let body = chunk.split("</CellSpace>").next().unwrap_or_default();
        let id = between(body, "gml:id=\"", "\"").expect("cell id").to_string();
        let zmin = body
            .split("<gml:pos>")
            .skip(1)
            .filter_map(|p| p.split("</gml:pos>").next())
            .filter_map(|p| p.split_whitespace().nth(2)?.parse::<f64>().ok())
            .fold(f64::INFINITY, f64::min);
        let state = between(body, "<duality xlink:href=\"#", "\"").expect("duality").to_string();
        cells.push((id, zmin, state));
    }
    let mut zs: Vec<f64> = cells.iter().map(|c| c.1).collect();
    zs.sort_by(f64::total_cmp);
    let mut floors: Vec<f64> = Vec::new();
    for z in zs {
        if floors.last().is_none_or(|&f| z - f > 1.0) {
            floors.push(z);
        }
    }
    let storeys = floors
        .iter()
        .map(|&f| cells.iter().filter(|c| c.1 >= f && c.1 - f <= 1.0).map(|c| c.0.clone()).collect())
        .collect();
    let cell_of = |state: &str| cells.iter().find(|c| c.2 == state).map(|c| c.0.clone());
    let mut pairs = BTreeSet::new();
    for chunk in FJK.split("<Transition ").skip(1) {
        let body = chunk.split("</Transition>").next().unwrap_or_default();
        let ends: Vec<String> = body
            .split("<connects xlink:href=\"#")
            .skip(1)
            .filter_map(|p| p.split('"').next())
            .filter_map(cell_of)
            .collect();
        if let [a, b] = ends.as_slice() {
            pairs.insert((a.min(b).clone(), a.max(b).clone()));
        }
    }
    FjkCount { storeys, pairs }
}

#[test]
fn indoorgml_fjk_house_every_storey_against_an_independent_count() {
    let count = fjk_count();
    assert_eq!(count.storeys.len(), 3, "basement, ground and upper floor");
    let most = import_indoorgml(FJK, &IndoorGmlParams::default()).expect("three storeys, none chosen");
    assert_eq!(most.storey, 0, "the basement has the most cells");
    assert!(most.outlined.warnings.iter().any(|w| w.contains("3 storeys") && w.contains("--storey")));
    for (k, cells) in count.storeys.iter().enumerate() {
        let imp = import_indoorgml(FJK, &IndoorGmlParams { storey: Some(k), ..Default::default() })
            .expect("imported");
        let c = check(&imp.outlined.plan).expect("analysed");
        let inside = count.pairs.iter().filter(|(a, b)| cells.contains(a) && cells.contains(b)).count();
        let vertical = count.pairs.iter().filter(|(a, b)| cells.contains(a) != cells.contains(b)).count();
        assert_eq!(imp.outlined.spaces, cells.len(), "storey {k}: every cell is a space");
        assert_eq!(c.rooms, cells.len(), "storey {k}: every cell is one room on the grid: {c:?}");
        assert_eq!((c.rooms_without_space, c.rooms_with_several_spaces), (0, 0), "storey {k}: {c:?}");
        assert!(imp.vertical_transitions >= vertical, "storey {k}: stairs left out");
        assert!(imp.outlined.warnings.is_empty(), "storey {k}: {:?}", imp.outlined.warnings);
        if k == 0 {
            // The basement is complete: each pair of cells joined by a transition gets one door.
            assert_eq!(c.doors_between_rooms, inside, "{c:?}");
            assert_eq!(imp.outlined.plan.doors.len(), inside);
            let topo = TopoGraph::from_plan(imp.outlined.plan.clone()).expect("graph");
            assert_eq!(topo.components().len(), 1, "one connected graph");
        } else {
            // The ground and upper floors' hallways are not cells of those storeys (the stairwell
            // cell ends at the ground floor): rooms joined across the missing hallway get a door in
            // each room's own wall instead.
            assert!(imp.outlined.plan.doors.len() >= inside, "storey {k}: every transition placed");
        }
    }
}

#[test]
fn indoorgml_cut_short_file_is_refused_naming_the_line() {
    let pnu =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/v103-PNU-bldg201_3d.gml"))
            .expect("fixture");
    let e = import_indoorgml(&pnu, &IndoorGmlParams::default()).expect_err("the copy ends inside an element");
    let msg = e.to_string();
    assert!(matches!(e, ImportError::Xml { .. }), "{msg}");
    assert!(msg.contains("cut short") && msg.contains(&format!("line {}", pnu.lines().count())), "{msg}");
    assert!(!msg.contains('\n'), "one line");
}

#[test]
fn osm_simple_indoor_tagging_levels_and_shared_walls() {
    let most = import_osm(SIT, &OsmParams::default()).expect("two levels, none chosen");
    assert_eq!(most.level, "0", "level 0 has the most spaces");
    assert!(most.outlined.warnings.iter().any(|w| w.contains("2 levels") && w.contains("--level")));
    let e = import_osm(SIT, &OsmParams { level: Some("7".into()), ..Default::default() })
        .expect_err("no level 7");
    assert!(e.to_string().contains("no level 7"), "{e}");

    let imp = import_osm(SIT, &OsmParams { level: Some("0".into()), ..Default::default() }).expect("level 0");
    // Independent count: closed ways tagged indoor=room|corridor whose level list holds 0.
    let ways = SIT.split("<way ").skip(1).filter(|w| {
        (w.contains("v=\"room\"") || w.contains("v=\"corridor\""))
            && between(w, "k=\"level\" v=\"", "\"").is_some_and(|l| l.split(';').any(|x| x == "0"))
    });
    assert_eq!(imp.outlined.spaces, ways.count());
    let c = check(&imp.outlined.plan).expect("analysed");
    assert_eq!((c.rooms, c.doors_between_rooms, c.exterior_doors), (4, 4, 1), "{c:?}");
    assert_eq!(imp.door_nodes, 5, "the level-1 door node is left out");
    let labels: BTreeSet<&str> = imp.outlined.plan.rooms.iter().map(|r| r.label.as_str()).collect();
    assert_eq!(labels, BTreeSet::from(["0.01", "0.02", "Corridor", "Stairs"]));
    assert_eq!(TopoGraph::from_plan(imp.outlined.plan.clone()).expect("graph").components().len(), 1);

    let up = import_osm(SIT, &OsmParams { level: Some("1".into()), ..Default::default() }).expect("level 1");
    let c = check(&up.outlined.plan).expect("analysed");
    assert_eq!((c.rooms, c.doors_between_rooms), (2, 1), "the stairs (level 0;1) are on level 1 too: {c:?}");
}

#[test]
fn osm_indoorosm_wall_gaps_doors_on_one_or_both_outlines_and_openings() {
    let imp =
        import_osm(IOSM, &OsmParams { level: Some("0".into()), ..Default::default() }).expect("level 0");
    assert_eq!(imp.scheme, vfnav_import::Scheme::IndoorOsm);
    let o = &imp.outlined;
    assert_eq!((o.spaces, o.openings, o.windows), (4, 1, 1));
    // Five door nodes: one door drawn on both outlines, three on one; they make four doors.
    assert_eq!(imp.door_nodes, 5);
    assert_eq!(o.doors, 4);
    let c = check(&o.plan).expect("analysed");
    assert_eq!((c.rooms, c.doors_between_rooms, c.exterior_doors, c.doors_to_nothing), (4, 4, 1, 0), "{c:?}");
    // The 0.2 m gaps are walls 0.2 m thick.
    assert!(o.plan.walls.iter().any(|w| (w.thickness - 0.2).abs() < 0.005), "a 0.2 m wall");
    // Door widths from the tags: 0.9, 1.0 (100 cm), 0.8 and 1.2 m.
    let mut widths: Vec<f64> = o.plan.doors.iter().map(|d| vfnav_floorplan::dist(d.a, d.b)).collect();
    widths.sort_by(f64::total_cmp);
    let want = [0.8, 0.9, 1.0, 1.2, 2.0];
    assert!(widths.iter().zip(want).all(|(w, x)| (w - x).abs() < 0.05), "{widths:?}");
    assert_eq!(TopoGraph::from_plan(o.plan.clone()).expect("graph").components().len(), 1);
    let up = import_osm(IOSM, &OsmParams { level: Some("1".into()), ..Default::default() }).expect("level 1");
    assert_eq!(up.outlined.plan.rooms[0].label, "101");
}

#[test]
fn osm_room_heights_give_the_plan_its_ceiling() {
    // The file gives every way `height=3`. Set the corridor 3.6 m, the hall 4.0, rooms 001 and
    // 002 (level 0) 2.7 m and 290 cm, room 101 (level 1) 3.1 m: level 0's ceiling is its rooms'
    // median (the upper of two; corridors and halls are often taller), level 1's its one room.
    let values = ["3.6 m", "4.0", "2.7", "290 cm", "3.1", "3"];
    let pieces: Vec<&str> = IOSM.split(r#"<tag k="height" v="3"/>"#).collect();
    assert_eq!(pieces.len(), values.len() + 1);
    let mut text = pieces[0].to_string();
    for (v, rest) in values.iter().zip(&pieces[1..]) {
        text += &format!(r#"<tag k="height" v="{v}"/>{rest}"#);
    }
    let at = |text: &str, level: &str| {
        import_osm(text, &OsmParams { level: Some(level.into()), ..Default::default() })
            .expect(level)
            .outlined
            .plan
            .ceiling_m
    };
    assert_eq!(at(&text, "0"), Some(2.9));
    assert_eq!(at(&text, "1"), Some(3.1));
    assert_eq!(at(IOSM, "0"), Some(3.0));
    // Without heights, none; a height that is no ceiling (90 m) is left out.
    assert_eq!(at(&IOSM.replace(r#"<tag k="height" v="3"/>"#, ""), "0"), None);
    assert_eq!(at(&text.replace(r#"v="3.1""#, r#"v="90""#), "1"), None);
}

#[test]
fn imported_plans_read_back_as_written() {
    let imp =
        import_osm(IOSM, &OsmParams { level: Some("0".into()), ..Default::default() }).expect("level 0");
    let text = imp.outlined.plan.to_json();
    let back = FloorPlan::from_json(&text).expect("reads back");
    assert_eq!(back, imp.outlined.plan);
}

/// A small deterministic generator (xorshift) for the mutation sweep.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Cuts, repeats, deletes or replaces a piece of `text` (at char boundaries).
fn mutate(text: &str, rng: &mut Rng) -> String {
    let chars: Vec<char> = text.chars().collect();
    let n = chars.len();
    let (i, len) = (rng.below(n), 1 + rng.below(64));
    let j = (i + len).min(n);
    let pieces = ["-", "1e308", "NaN", "\"", "<", "/>", "999999999", ";", "0", " ", "]", "{"];
    let mut out: Vec<char> = match rng.below(5) {
        0 => chars[..i].to_vec(),
        1 => [&chars[..j], &chars[i..]].concat(),
        2 => [&chars[..i], &chars[j..]].concat(),
        3 => {
            [&chars[..i], &pieces[rng.below(pieces.len())].chars().collect::<Vec<_>>(), &chars[j..]].concat()
        }
        _ => {
            let mut c = chars.clone();
            for k in i..j {
                if c[k].is_ascii_digit() {
                    c[k] = char::from(b'0' + rng.below(10) as u8);
                }
            }
            c
        }
    };
    out.truncate(out.len().min(4 * n));
    out.into_iter().collect()
}

#[test]
fn mutated_inputs_never_panic_and_refusals_are_one_line() {
    let zind = r#"{"scale_meters_per_coordinate": {"floor_01": 1.0}, "redraw": {"floor_01": {
        "room_01": {"vertices": [[0,0],[4,0],[4,3],[0,3]], "doors": [[[4,1],[4,1.9]]], "windows": [], "pins": []},
        "room_02": {"vertices": [[4.1,0],[8,0],[8,3],[4.1,3]], "doors": [], "windows": [], "pins": []}}}}"#;
    // A small IndoorGML document: the FJK basement's first cells are enough to reach every branch.
    let small_gml = {
        let c8 = FJK.find("<CellSpace gml:id=\"C8\"").expect("cell C8");
        let end = FJK[..c8].rfind("<cellSpaceMember>").expect("its member");
        format!("{}</PrimalSpaceFeatures></primalSpaceFeatures></IndoorFeatures>", &FJK[..end])
    };
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut refused = 0;
    for round in 0..300 {
        for (name, base) in [("osm", SIT), ("osm", IOSM), ("zind", zind), ("indoorgml", small_gml.as_str())] {
            let text = mutate(base, &mut rng);
            let r = match name {
                "osm" => import_osm(&text, &OsmParams { level: Some("0".into()), ..Default::default() })
                    .map(|i| i.outlined),
                "zind" => import_zind(&text, &ZindParams::default()).map(|i| i.outlined),
                _ => import_indoorgml(&text, &IndoorGmlParams { storey: Some(0), ..Default::default() })
                    .map(|i| i.outlined),
            };
            match r {
                Ok(o) => {
                    o.plan.validate().expect("an accepted plan is valid");
                }
                Err(e) => {
                    refused += 1;
                    let msg = e.to_string();
                    assert!(!msg.is_empty() && !msg.contains('\n'), "round {round} {name}: {msg:?}");
                }
            }
        }
    }
    assert!(refused > 100, "most mutations are refused ({refused})");
}
