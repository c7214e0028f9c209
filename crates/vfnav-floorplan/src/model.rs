//! The floor plan model and its `vfnav-floorplan/1` JSON form (see `docs/FORMATS.md`).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{FloorPlanError, Result};
use crate::geom::{self, Point};

/// The format tag this crate reads and writes.
pub const FORMAT: &str = "vfnav-floorplan/1";
/// Wall thickness when the JSON omits it, in metres.
pub const DEFAULT_WALL_THICKNESS_M: f64 = 0.1;
/// The largest side of a plan's bounding box the format accepts, in metres.
pub const MAX_EXTENT_M: f64 = 500.0;
/// Segments shorter than this are refused as zero-length, in metres.
pub(crate) const MIN_SEGMENT_M: f64 = 1e-6;

fn default_thickness() -> f64 {
    DEFAULT_WALL_THICKNESS_M
}

fn default_open() -> bool {
    true
}

/// A wall: its centre line from `a` to `b` and its thickness, metres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Wall {
    /// One end of the centre line.
    pub a: Point,
    /// The other end.
    pub b: Point,
    /// Full thickness across the centre line.
    #[serde(default = "default_thickness")]
    pub thickness: f64,
}

/// A door on a wall line; where it overlaps a wall the door wins (the span is an opening).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Door {
    /// One end of the opening.
    pub a: Point,
    /// The other end.
    pub b: Point,
    /// An open door can be passed and seen through; a closed one blocks both.
    #[serde(default = "default_open")]
    pub open: bool,
}

/// A window on a wall line: a wall for motion, with a different look.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Window {
    /// One end.
    pub a: Point,
    /// The other end.
    pub b: Point,
}

/// A room label placed somewhere inside a room (informational; rooms come from geometry).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RoomLabel {
    /// What the room is, as `kitchen`.
    pub label: String,
    /// A point inside the room.
    pub at: Point,
}

/// A building floor: walls, doors, windows and optional room labels, in metres.
#[derive(Clone, Debug, PartialEq)]
pub struct FloorPlan {
    /// A short name, as `house-017`.
    pub name: String,
    /// Wall centre lines.
    pub walls: Vec<Wall>,
    /// Doors.
    pub doors: Vec<Door>,
    /// Windows.
    pub windows: Vec<Window>,
    /// Room labels.
    pub rooms: Vec<RoomLabel>,
    /// Floor-to-ceiling height, metres, when the plan knows it (optional; written only when
    /// set). What `vfnav localize` uses when not told, and what the simulator builds walls to.
    pub ceiling_m: Option<f64>,
}

/// Plausible ceiling heights of [`FloorPlan::ceiling_m`], metres.
pub const CEILING_RANGE_M: (f64, f64) = (1.5, 20.0);

/// The document as it is on disk; `format` is checked before anything else.
#[derive(Deserialize)]
struct Document {
    #[serde(default)]
    name: String,
    walls: Vec<Wall>,
    #[serde(default)]
    doors: Vec<Door>,
    #[serde(default)]
    windows: Vec<Window>,
    #[serde(default)]
    rooms: Vec<RoomLabel>,
    #[serde(default)]
    ceiling_m: Option<f64>,
}

#[derive(Deserialize)]
struct FormatOnly {
    format: Option<serde_json::Value>,
}

/// Which other format vfnav imports `text` looks like: `(what, import subcommand)`, as
/// `("an IndoorGML document", "indoorgml")`; `None` for anything else.
pub fn other_format(text: &str) -> Option<(&'static str, &'static str)> {
    let head: String = text.trim_start_matches('\u{feff}').trim_start().chars().take(4096).collect();
    if head.starts_with('<') {
        if head.contains("IndoorFeatures") {
            return Some(("an IndoorGML document", "indoorgml"));
        }
        if head.contains("<osm") {
            return Some(("an OpenStreetMap XML file", "osm"));
        }
        return None;
    }
    if head.starts_with('{') {
        let zind =
            ["\"redraw\"", "\"merger\"", "\"scale_meters_per_coordinate\""].iter().any(|k| text.contains(k));
        return zind.then_some(("a ZInD zind_data.json", "zind"));
    }
    let line = head.lines().map(str::trim).find(|l| !l.is_empty())?;
    let tokens: Vec<&str> = line.split_whitespace().collect();
    let numeric = tokens.iter().take(4).all(|t| t.parse::<f64>().is_ok());
    (tokens.len() >= 5 && numeric).then_some(("an R2V annotation file", "r2v"))
}

impl FloorPlan {
    /// Reads a plan from `vfnav-floorplan/1` JSON text and validates it.
    ///
    /// Never panics: any input that is not a valid plan gives an error naming the field.
    pub fn from_json(text: &str) -> Result<Self> {
        let other = |e: FloorPlanError| match other_format(text) {
            Some((what, command)) => FloorPlanError::OtherFormat { what, command },
            None => e,
        };
        let tag: FormatOnly = serde_json::from_str(text)
            .map_err(|e| other(FloorPlanError::Json { path: ".".into(), message: e.to_string() }))?;
        match tag.format {
            Some(serde_json::Value::String(s)) if s == FORMAT => {}
            Some(serde_json::Value::String(s)) => {
                return Err(FloorPlanError::Format { found: s, expected: FORMAT });
            }
            Some(other) => {
                return Err(FloorPlanError::Format { found: other.to_string(), expected: FORMAT });
            }
            None => return Err(other(FloorPlanError::Format { found: String::new(), expected: FORMAT })),
        }
        let mut de = serde_json::Deserializer::from_str(text);
        let doc: Document = serde_path_to_error::deserialize(&mut de).map_err(|e| FloorPlanError::Json {
            path: e.path().to_string(),
            message: e.inner().to_string(),
        })?;
        let plan = FloorPlan {
            name: doc.name,
            walls: doc.walls,
            doors: doc.doors,
            windows: doc.windows,
            rooms: doc.rooms,
            ceiling_m: doc.ceiling_m,
        };
        plan.validate()?;
        Ok(plan)
    }

    /// Reads and validates a plan file.
    pub fn read(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|source| FloorPlanError::Io { path: path.to_path_buf(), source })?;
        Self::from_json(&text)
    }

    /// Writes the plan as `vfnav-floorplan/1` JSON: one element per line, stable bytes
    /// (writing what was read gives the same bytes back).
    pub fn to_json(&self) -> String {
        fn list<T: Serialize>(out: &mut String, key: &str, items: &[T], last: bool) {
            out.push_str(&format!("  \"{key}\": ["));
            for (i, item) in items.iter().enumerate() {
                out.push_str(if i == 0 { "\n    " } else { ",\n    " });
                // Serializing these plain structs cannot fail.
                out.push_str(&serde_json::to_string(item).unwrap_or_default());
            }
            if !items.is_empty() {
                out.push_str("\n  ");
            }
            out.push(']');
            out.push_str(if last { "\n" } else { ",\n" });
        }
        let mut out = String::from("{\n");
        out.push_str(&format!("  \"format\": \"{FORMAT}\",\n"));
        out.push_str(&format!("  \"name\": {},\n", serde_json::to_string(&self.name).unwrap_or_default()));
        if let Some(c) = self.ceiling_m {
            out.push_str(&format!("  \"ceiling_m\": {},\n", serde_json::to_string(&c).unwrap_or_default()));
        }
        list(&mut out, "walls", &self.walls, false);
        list(&mut out, "doors", &self.doors, false);
        list(&mut out, "windows", &self.windows, false);
        list(&mut out, "rooms", &self.rooms, true);
        out.push_str("}\n");
        out
    }

    /// Writes the plan to a file.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        std::fs::write(path, self.to_json())
            .map_err(|source| FloorPlanError::Io { path: path.to_path_buf(), source })
    }

    /// Checks every rule of the format: finite coordinates, no zero-length segments, positive
    /// thickness, at least one wall, and an extent within [`MAX_EXTENT_M`].
    pub fn validate(&self) -> Result<()> {
        if self.walls.is_empty() {
            return Err(FloorPlanError::NoWalls);
        }
        let segment = |kind: &str, i: usize, a: Point, b: Point| -> Result<()> {
            for (end, p) in [("a", a), ("b", b)] {
                if !(p[0].is_finite() && p[1].is_finite()) {
                    return Err(FloorPlanError::Invalid {
                        field: format!("{kind}[{i}].{end}"),
                        reason: format!("has a non-finite coordinate {p:?}"),
                    });
                }
            }
            if geom::dist(a, b) < MIN_SEGMENT_M {
                return Err(FloorPlanError::Invalid {
                    field: format!("{kind}[{i}]"),
                    reason: format!("is a zero-length segment at {a:?}"),
                });
            }
            Ok(())
        };
        for (i, w) in self.walls.iter().enumerate() {
            segment("walls", i, w.a, w.b)?;
            if !(w.thickness.is_finite() && w.thickness > 0.0 && w.thickness <= 5.0) {
                return Err(FloorPlanError::Invalid {
                    field: format!("walls[{i}].thickness"),
                    reason: format!("is {}; it must be in (0, 5] m", w.thickness),
                });
            }
        }
        for (i, d) in self.doors.iter().enumerate() {
            segment("doors", i, d.a, d.b)?;
        }
        for (i, w) in self.windows.iter().enumerate() {
            segment("windows", i, w.a, w.b)?;
        }
        for (i, r) in self.rooms.iter().enumerate() {
            if !(r.at[0].is_finite() && r.at[1].is_finite()) {
                return Err(FloorPlanError::Invalid {
                    field: format!("rooms[{i}].at"),
                    reason: format!("has a non-finite coordinate {:?}", r.at),
                });
            }
        }
        if let Some(c) = self.ceiling_m
            && !(c.is_finite() && (CEILING_RANGE_M.0..=CEILING_RANGE_M.1).contains(&c))
        {
            return Err(FloorPlanError::Invalid {
                field: "ceiling_m".into(),
                reason: format!("is {c}; it must be in [{}, {}] m", CEILING_RANGE_M.0, CEILING_RANGE_M.1),
            });
        }
        let (lo, hi) = self.bounds();
        let extent_m = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        if extent_m > MAX_EXTENT_M {
            return Err(FloorPlanError::TooLarge { extent_m, limit_m: MAX_EXTENT_M });
        }
        Ok(())
    }

    /// The bounding box `(min, max)` of walls, doors and windows (thickness not included).
    pub fn bounds(&self) -> (Point, Point) {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        let points = self
            .walls
            .iter()
            .flat_map(|w| [w.a, w.b])
            .chain(self.doors.iter().flat_map(|d| [d.a, d.b]))
            .chain(self.windows.iter().flat_map(|w| [w.a, w.b]));
        for p in points {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        (lo, hi)
    }

    /// The largest wall thickness, metres.
    pub fn max_thickness(&self) -> f64 {
        self.walls.iter().map(|w| w.thickness).fold(DEFAULT_WALL_THICKNESS_M, f64::max)
    }

    /// Where walls split the opening of door `door`: the distances along it from its end `a`,
    /// metres, sorted, at which the centre line of a wall across it (more than 20° off the
    /// door's line) crosses or meets it, more than 2 cm inside either end. A wall through a
    /// door's end (a jamb) is no cut; a partition under a wide door, or a stub of wall reaching
    /// into a doorway as hand-drawn plans have them, is. Empty for a door the plan does not have
    /// or of no length.
    pub fn door_cuts(&self, door: usize) -> Vec<f64> {
        const END_M: f64 = 0.02;
        let Some(d) = self.doors.get(door) else { return Vec::new() };
        let (r, len) = (geom::sub(d.b, d.a), geom::dist(d.a, d.b));
        if len < 1e-9 {
            return Vec::new();
        }
        let min_sin = 20f64.to_radians().sin();
        let mut cuts: Vec<f64> = self
            .walls
            .iter()
            .filter_map(|w| {
                let (s, wlen) = (geom::sub(w.b, w.a), geom::dist(w.a, w.b));
                let den = geom::cross(r, s);
                if wlen < 1e-9 || den.abs() <= min_sin * len * wlen {
                    return None;
                }
                let ca = geom::sub(w.a, d.a);
                let t = geom::cross(ca, s) / den * len;
                let u = geom::cross(ca, r) / den * wlen;
                let on_wall = (-END_M..=wlen + END_M).contains(&u);
                (on_wall && t > END_M && t < len - END_M).then_some(t)
            })
            .collect();
        cuts.sort_by(f64::total_cmp);
        cuts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SAMPLE: &str = r#"{
  "format": "vfnav-floorplan/1",
  "name": "house-017",
  "walls":   [{"a": [0.0, 0.0], "b": [6.0, 0.0], "thickness": 0.1}],
  "doors":   [{"a": [2.0, 0.0], "b": [2.9, 0.0], "open": true}],
  "windows": [{"a": [4.0, 0.0], "b": [5.2, 0.0]}],
  "rooms":   [{"label": "kitchen", "at": [1.0, 1.5]}]
}"#;

    /// A wall across the door between its ends cuts it; one through an end (a jamb), one along
    /// the door's line, or one that stops short of it does not.
    #[test]
    fn door_cuts_are_the_walls_across_a_door_between_its_ends() {
        let wall = |a: Point, b: Point| Wall { a, b, thickness: 0.1 };
        let mut plan = FloorPlan::from_json(SAMPLE).unwrap();
        // The door runs from x = 2.0 to 2.9 on y = 0 (along the sample's wall).
        plan.walls.extend([
            wall([2.0, -1.0], [2.0, 1.0]),   // a jamb through end a
            wall([2.9, 0.0], [2.9, 2.0]),    // a jamb meeting end b
            wall([2.3, 0.05], [2.3, 2.0]),   // stops 5 cm short of the door line
            wall([2.6, 0.0], [2.6, 1.5]),    // a partition meeting it, 0.6 m from a
            wall([2.05, -0.3], [2.15, 0.3]), // a stub crossing it slantwise, 0.1 m from a
            wall([2.1, 0.0], [2.8, 0.2]),    // 16° off the door's line: along it, no cut
        ]);
        let cuts = plan.door_cuts(0);
        assert_eq!(cuts.len(), 2, "{cuts:?}");
        assert!((cuts[0] - 0.1).abs() < 1e-9 && (cuts[1] - 0.6).abs() < 1e-9, "{cuts:?}");
        // Measured from end a whichever way the door is drawn.
        plan.doors[0] = Door { a: [2.9, 0.0], b: [2.0, 0.0], open: true };
        let back = plan.door_cuts(0);
        assert!((back[0] - 0.3).abs() < 1e-9 && (back[1] - 0.8).abs() < 1e-9, "{back:?}");
        assert!(plan.door_cuts(1).is_empty(), "no such door");
        plan.doors[0].b = plan.doors[0].a;
        assert!(plan.door_cuts(0).is_empty(), "a door of no length");
    }

    #[test]
    fn reads_the_brief_example() {
        let plan = FloorPlan::from_json(SAMPLE).unwrap();
        assert_eq!(plan.name, "house-017");
        assert_eq!(plan.walls.len(), 1);
        assert_eq!(plan.doors[0].b, [2.9, 0.0]);
        assert_eq!(plan.rooms[0].label, "kitchen");
    }

    #[test]
    fn a_ceiling_height_is_optional_read_written_only_when_set_and_checked() {
        let plain = FloorPlan::from_json(SAMPLE).unwrap();
        assert_eq!(plain.ceiling_m, None);
        assert!(!plain.to_json().contains("ceiling_m"), "old files keep their bytes");
        let with =
            SAMPLE.replace("\"name\": \"house-017\",", "\"name\": \"house-017\",\n  \"ceiling_m\": 2.45,");
        let plan = FloorPlan::from_json(&with).unwrap();
        assert_eq!(plan.ceiling_m, Some(2.45));
        let again = FloorPlan::from_json(&plan.to_json()).unwrap();
        assert_eq!(again, plan);
        assert_eq!(again.to_json(), plan.to_json());
        for bad in ["0.4", "-2", "1e9"] {
            let text = SAMPLE
                .replace("\"name\": \"house-017\",", &format!("\"name\": \"h\", \"ceiling_m\": {bad},"));
            let e = FloorPlan::from_json(&text).unwrap_err().to_string();
            assert!(e.contains("ceiling_m") && e.contains("[1.5, 20] m"), "{bad}: {e}");
        }
        let text = SAMPLE.replace("\"name\": \"house-017\",", "\"name\": \"h\", \"ceiling_m\": \"high\",");
        assert!(FloorPlan::from_json(&text).unwrap_err().to_string().contains("ceiling_m"));
    }

    #[test]
    fn defaults_and_unknown_fields() {
        let text = r#"{"format": "vfnav-floorplan/1", "extra": 3,
            "walls": [{"a": [0, 0], "b": [1, 0], "colour": "red"}],
            "doors": [{"a": [0.2, 0], "b": [0.8, 0]}]}"#;
        let plan = FloorPlan::from_json(text).unwrap();
        assert_eq!(plan.walls[0].thickness, DEFAULT_WALL_THICKNESS_M);
        assert!(plan.doors[0].open);
        assert!(plan.rooms.is_empty() && plan.windows.is_empty());
        assert_eq!(plan.name, "");
    }

    #[test]
    fn round_trip_bytes() {
        let plan = FloorPlan::from_json(SAMPLE).unwrap();
        let text = plan.to_json();
        let again = FloorPlan::from_json(&text).unwrap();
        assert_eq!(again, plan);
        assert_eq!(again.to_json(), text);
    }

    fn err(text: &str) -> String {
        FloorPlan::from_json(text).unwrap_err().to_string()
    }

    #[test]
    fn errors_name_field_and_index() {
        let e = err(r#"{"format": "vfnav-floorplan/2", "walls": []}"#);
        assert!(e.contains("vfnav-floorplan/2"), "{e}");
        let e = err(r#"{"walls": []}"#);
        assert!(e.contains("unsupported format"), "{e}");
        let e = err(r#"{"format": "vfnav-floorplan/1", "walls": []}"#);
        assert!(e.contains("walls"), "{e}");
        let e = err(
            r#"{"format": "vfnav-floorplan/1", "walls": [{"a": [0,0], "b": [1,0]}, {"a": [2,2], "b": [2,2]}]}"#,
        );
        assert!(e.contains("walls[1]") && e.contains("zero-length"), "{e}");
        let e =
            err(r#"{"format": "vfnav-floorplan/1", "walls": [{"a": [0,0], "b": [1,0], "thickness": "x"}]}"#);
        assert!(e.contains("walls[0].thickness"), "{e}");
        let e =
            err(r#"{"format": "vfnav-floorplan/1", "walls": [{"a": [0,0], "b": [1,0], "thickness": -1}]}"#);
        assert!(e.contains("walls[0].thickness"), "{e}");
        let e = err(r#"{"format": "vfnav-floorplan/1", "walls": [{"a": [0,0], "b": [501,0]}]}"#);
        assert!(e.contains("exceeds"), "{e}");
        let e = err(
            r#"{"format": "vfnav-floorplan/1", "walls": [{"a": [0,0], "b": [1,0]}], "doors": [{"a": [0], "b": [1,0]}]}"#,
        );
        assert!(e.contains("doors[0].a"), "{e}");
        let e = err(r#"{"format": "vfnav-floorplan/1", "walls": [{"a": [0,0], "b": [1e999,0]}]}"#);
        assert!(e.contains("walls[0].b"), "{e}");
    }

    #[test]
    fn non_finite_values_built_in_code_are_refused() {
        let mut plan = FloorPlan::from_json(SAMPLE).unwrap();
        plan.doors[0].a[1] = f64::NAN;
        let e = plan.validate().unwrap_err().to_string();
        assert!(e.contains("doors[0].a") && e.contains("non-finite"), "{e}");
        plan.doors[0].a[1] = 0.0;
        plan.rooms[0].at[0] = f64::INFINITY;
        assert!(plan.validate().unwrap_err().to_string().contains("rooms[0].at"));
    }

    #[test]
    fn other_formats_point_to_their_importer() {
        let cases = [
            ("0 0 100 0 wall 1 1\n100 0 100 80 wall 1 1\n", "vfnav import r2v"),
            ("<?xml version=\"1.0\"?>\n<core:IndoorFeatures xmlns:core=\"x\"/>", "vfnav import indoorgml"),
            ("<?xml version='1.0'?><osm version=\"0.6\"></osm>", "vfnav import osm"),
            ("{\"scale_meters_per_coordinate\": {}, \"redraw\": {}}", "vfnav import zind"),
        ];
        for (text, hint) in cases {
            let e = FloorPlan::from_json(text).expect_err("not a plan");
            assert!(e.to_string().contains(hint), "{e}");
        }
        let e = FloorPlan::from_json("{\"walls\": []}").expect_err("no format");
        assert!(matches!(e, FloorPlanError::Format { .. }), "{e}");
        assert!(other_format("hello world").is_none());
    }
}
