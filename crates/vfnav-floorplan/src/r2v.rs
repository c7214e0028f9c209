//! Importer for R2V vector annotations (Liu et al., ICCV 2017): one `x1 y1 x2 y2 category d1 d2`
//! line per element, in image pixels with y growing downwards.

use crate::error::{FloorPlanError, Result};
use crate::geom::{self, Point};
use crate::model::{DEFAULT_WALL_THICKNESS_M, Door, FloorPlan, RoomLabel, Wall};

/// The width the plan's lower-quartile door segment is taken to have when estimating the scale,
/// metres: a standard hinged interior door. (Door segments also mark wide sliding doors, balcony
/// openings and windows, which inflate the median; the narrow end is the standard door.)
pub const ASSUMED_DOOR_WIDTH_M: f64 = 0.75;
/// Metres per pixel when a plan has no doors to estimate from: 0.75 m over the R2V slice's
/// lower-quartile door segment of 30 px.
pub const FALLBACK_M_PER_PX: f64 = ASSUMED_DOOR_WIDTH_M / 30.0;

/// Categories that are room labels (everything else but `wall` and `door` is a fixture).
pub const ROOM_CATEGORIES: &[&str] = &[
    "living_room",
    "kitchen",
    "bedroom",
    "bathroom",
    "restroom",
    "washing_room",
    "closet",
    "balcony",
    "corridor",
    "dining_room",
    "laundry_room",
    "office",
    "storage",
];

/// Knobs of [`import_r2v`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct R2vParams {
    /// Metres per pixel; `None` estimates it from the plan's doors (see [`estimate_m_per_px`]).
    pub m_per_px: Option<f64>,
    /// The plan's name.
    pub name: String,
}

/// The result of an import: the plan and what the importer decided.
#[derive(Clone, Debug, PartialEq)]
pub struct R2vImport {
    /// The plan, in metres, y up, its bounding box's lower-left corner at (0, 0).
    pub plan: FloorPlan,
    /// The scale used.
    pub m_per_px: f64,
    /// Whether the scale was estimated from the doors.
    pub estimated_scale: bool,
    /// Zero-length walls and doors dropped.
    pub dropped: usize,
    /// Doors that lie on no wall line (kept as they are).
    pub doors_off_walls: usize,
}

struct Line {
    p: Point,
    q: Point,
    category: String,
}

fn parse(text: &str) -> Result<Vec<Line>> {
    let mut out = Vec::new();
    for (n, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.len() < 5 {
            return Err(FloorPlanError::R2v {
                line: n + 1,
                reason: format!("expected `x1 y1 x2 y2 category ...`, got {} fields", fields.len()),
            });
        }
        let mut v = [0.0; 4];
        for k in 0..4 {
            v[k] = fields[k].parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| {
                FloorPlanError::R2v { line: n + 1, reason: format!("`{}` is not a finite number", fields[k]) }
            })?;
        }
        out.push(Line { p: [v[0], v[1]], q: [v[2], v[3]], category: fields[4].to_string() });
    }
    Ok(out)
}

/// The scale estimate: the plan's lower-quartile door segment (nearest rank) is
/// [`ASSUMED_DOOR_WIDTH_M`] wide. `None` without doors.
pub fn estimate_m_per_px(door_lengths_px: &[f64]) -> Option<f64> {
    let mut v: Vec<f64> = door_lengths_px.iter().copied().filter(|l| *l > 0.0).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let q25 = v[(v.len() - 1) / 4];
    Some(ASSUMED_DOOR_WIDTH_M / q25)
}

/// Imports R2V annotation text. Walls become centre lines of the default thickness, doors are
/// snapped onto the wall line they lie on and carved out of it, room-label boxes become `rooms`
/// at their centres; fixtures are dropped. Image y is flipped and the plan moved so that its
/// bounding box starts at (0, 0).
pub fn import_r2v(text: &str, params: &R2vParams) -> Result<R2vImport> {
    if let Some(s) = params.m_per_px
        && !(s.is_finite() && s > 0.0)
    {
        return Err(FloorPlanError::Param { name: "m_per_px", reason: format!("is {s}; it must be > 0") });
    }
    let lines = parse(text)?;
    let mut dropped = 0;
    let mut walls_px = Vec::new();
    let mut doors_px = Vec::new();
    let mut labels_px = Vec::new();
    for l in &lines {
        match l.category.as_str() {
            "wall" | "door" if geom::dist(l.p, l.q) < 1e-9 => dropped += 1,
            "wall" => walls_px.push((l.p, l.q)),
            "door" => doors_px.push((l.p, l.q)),
            c if ROOM_CATEGORIES.contains(&c) => labels_px.push((c.to_string(), geom::midpoint(l.p, l.q))),
            _ => {}
        }
    }
    if walls_px.is_empty() {
        return Err(FloorPlanError::NoWalls);
    }
    let door_lengths: Vec<f64> = doors_px.iter().map(|(p, q)| geom::dist(*p, *q)).collect();
    let (m_per_px, estimated_scale) = match params.m_per_px {
        Some(s) => (s, false),
        None => (estimate_m_per_px(&door_lengths).unwrap_or(FALLBACK_M_PER_PX), true),
    };

    // Snap each door onto the wall line it lies on (within a few pixels or half a wall).
    let tol_px = (DEFAULT_WALL_THICKNESS_M / m_per_px).max(3.0);
    let mut doors_off_walls = 0;
    let mut snapped = Vec::with_capacity(doors_px.len());
    for &(p, q) in &doors_px {
        let host = walls_px.iter().find(|(a, b)| geom::span_on_wall(*a, *b, p, q, tol_px).is_some());
        match host {
            Some(&(a, b)) => {
                let d = geom::sub(b, a);
                let len = d[0].hypot(d[1]);
                let u = [d[0] / len, d[1] / len];
                let proj = |x: Point| geom::add_scaled(a, geom::dot(geom::sub(x, a), u), u);
                snapped.push((proj(p), proj(q)));
            }
            None => {
                doors_off_walls += 1;
                snapped.push((p, q));
            }
        }
    }

    // Carve door spans out of the walls.
    let mut carved = Vec::new();
    for &(a, b) in &walls_px {
        let d = geom::sub(b, a);
        let len = d[0].hypot(d[1]);
        let u = [d[0] / len, d[1] / len];
        let mut cuts: Vec<(f64, f64)> =
            snapped.iter().filter_map(|&(p, q)| geom::span_on_wall(a, b, p, q, 1e-6 + 0.5)).collect();
        cuts.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut t = 0.0;
        for (c0, c1) in cuts {
            if c0 - t > 1e-6 {
                carved.push((geom::add_scaled(a, t, u), geom::add_scaled(a, c0, u)));
            }
            t = t.max(c1);
        }
        if len - t > 1e-6 {
            carved.push((geom::add_scaled(a, t, u), b));
        }
    }

    // Pixels to metres: flip y, origin at the lower-left of the bounding box.
    let (mut xmin, mut ymax) = (f64::INFINITY, f64::NEG_INFINITY);
    for (p, q) in walls_px.iter().chain(doors_px.iter()) {
        xmin = xmin.min(p[0]).min(q[0]);
        ymax = ymax.max(p[1]).max(q[1]);
    }
    let to_m = |p: Point| -> Point { [(p[0] - xmin) * m_per_px, (ymax - p[1]) * m_per_px] };
    let plan = FloorPlan {
        name: params.name.clone(),
        walls: carved
            .iter()
            .filter(|(p, q)| geom::dist(*p, *q) * m_per_px >= 1e-3)
            .map(|&(p, q)| Wall { a: to_m(p), b: to_m(q), thickness: DEFAULT_WALL_THICKNESS_M })
            .collect(),
        doors: snapped.iter().map(|&(p, q)| Door { a: to_m(p), b: to_m(q), open: true }).collect(),
        windows: Vec::new(),
        rooms: labels_px.into_iter().map(|(label, at)| RoomLabel { label, at: to_m(at) }).collect(),
        ceiling_m: None,
    };
    plan.validate()?;
    Ok(R2vImport { plan, m_per_px, estimated_scale, dropped, doors_off_walls })
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str = "0\t0\t100\t0\twall\t1\t1\t\n\
        100\t0\t100\t100\twall\t1\t1\n\
        100\t100\t0\t100\twall\t1\t1\n\
        0\t100\t0\t0\twall\t1\t1\n\
        50\t0\t50\t100\twall\t1\t1\n\
        50\t40\t50\t80\tdoor\t1\t1\n\
        10\t10\t30\t30\tkitchen\t1\t1\n\
        60\t60\t70\t70\ttoilet\t1\t1\n";

    #[test]
    fn imports_walls_doors_and_labels() {
        let imp = import_r2v(SMALL, &R2vParams { m_per_px: Some(0.05), name: "s".into() }).unwrap();
        let plan = &imp.plan;
        assert_eq!(plan.walls.len(), 6, "the middle wall is cut in two around its door");
        assert_eq!(plan.doors.len(), 1);
        // y flipped: the door from image y 40..80 is at 5 - 2 = 3 m .. 5 - 4 = 1 m.
        assert_eq!(plan.doors[0].a, [2.5, 3.0]);
        assert_eq!(plan.doors[0].b, [2.5, 1.0]);
        assert_eq!(plan.rooms.len(), 1, "fixtures are dropped");
        assert_eq!(plan.rooms[0].label, "kitchen");
        assert_eq!(plan.rooms[0].at, [1.0, 4.0]);
        assert!(!imp.estimated_scale);
    }

    #[test]
    fn scale_from_the_lower_quartile_door() {
        let imp = import_r2v(SMALL, &R2vParams::default()).unwrap();
        assert!(imp.estimated_scale);
        assert!((imp.m_per_px - 0.75 / 40.0).abs() < 1e-12);
        assert_eq!(estimate_m_per_px(&[50.0, 40.0, 20.0]), Some(0.75 / 20.0));
        assert_eq!(estimate_m_per_px(&[50.0, 40.0, 20.0, 30.0, 60.0]), Some(0.75 / 30.0));
        assert_eq!(estimate_m_per_px(&[]), None);
    }

    #[test]
    fn bad_lines_name_the_line() {
        let e = import_r2v("0 0 1 1 wall\n0 0 x 1 wall\n", &R2vParams::default()).unwrap_err();
        assert!(e.to_string().contains("line 2"), "{e}");
        let e = import_r2v("0 0 1\n", &R2vParams::default()).unwrap_err();
        assert!(e.to_string().contains("line 1"), "{e}");
        let e = import_r2v("0 0 1 1 door\n", &R2vParams::default()).unwrap_err();
        assert!(e.to_string().contains("at least one wall"), "{e}");
        let e = import_r2v(SMALL, &R2vParams { m_per_px: Some(-1.0), name: String::new() }).unwrap_err();
        assert!(e.to_string().contains("m_per_px"), "{e}");
    }
}
