//! Plane geometry helpers.

/// A point or vector in the plane, metres: `[x, y]`, x east, y north.
pub type Point = [f64; 2];

/// `a - b`.
#[inline]
pub fn sub(a: Point, b: Point) -> Point {
    [a[0] - b[0], a[1] - b[1]]
}

/// `a + s·b`.
#[inline]
pub fn add_scaled(a: Point, s: f64, b: Point) -> Point {
    [a[0] + s * b[0], a[1] + s * b[1]]
}

/// Dot product.
#[inline]
pub fn dot(a: Point, b: Point) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// z of the cross product.
#[inline]
pub fn cross(a: Point, b: Point) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

/// Euclidean distance.
#[inline]
pub fn dist(a: Point, b: Point) -> f64 {
    let d = sub(a, b);
    d[0].hypot(d[1])
}

/// Midpoint of a segment.
#[inline]
pub fn midpoint(a: Point, b: Point) -> Point {
    [(a[0] + b[0]) * 0.5, (a[1] + b[1]) * 0.5]
}

/// Distance from `p` to the segment `a`–`b`.
pub fn dist_to_segment(p: Point, a: Point, b: Point) -> f64 {
    let ab = sub(b, a);
    let len2 = dot(ab, ab);
    let t = if len2 > 0.0 { (dot(sub(p, a), ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
    dist(p, add_scaled(a, t, ab))
}

/// Shortest distance between segments `a`–`b` and `c`–`d`, and the point of `a`–`b` where it
/// is reached (the crossing when they cross).
pub fn segment_gap(a: Point, b: Point, c: Point, d: Point) -> (f64, Point) {
    let r = sub(b, a);
    let s = sub(d, c);
    let den = cross(r, s);
    if den.abs() > 1e-12 {
        let t = cross(sub(c, a), s) / den;
        let u = cross(sub(c, a), r) / den;
        if (0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u) {
            return (0.0, add_scaled(a, t, r));
        }
    }
    let mut best = (f64::INFINITY, a);
    for (q, on_ab) in [(c, true), (d, true), (a, false), (b, false)] {
        if on_ab {
            let len2 = dot(r, r);
            let t = if len2 > 0.0 { (dot(sub(q, a), r) / len2).clamp(0.0, 1.0) } else { 0.0 };
            let foot = add_scaled(a, t, r);
            let dd = dist(q, foot);
            if dd < best.0 {
                best = (dd, foot);
            }
        } else {
            let dd = dist_to_segment(q, c, d);
            if dd < best.0 {
                best = (dd, q);
            }
        }
    }
    best
}

/// Tolerances for deciding that a door or window lies on a wall.
const PARALLEL_SIN: f64 = 0.03;

/// The span `[t0, t1]` (metres along the wall from `a`) that segment `p`–`q` covers on the wall
/// `a`–`b`, if `p`–`q` is parallel to it and within `max_offset` of its centre line.
pub(crate) fn span_on_wall(a: Point, b: Point, p: Point, q: Point, max_offset: f64) -> Option<(f64, f64)> {
    let d = sub(b, a);
    let len = d[0].hypot(d[1]);
    let u = [d[0] / len, d[1] / len];
    let e = sub(q, p);
    let elen = e[0].hypot(e[1]);
    if elen <= 0.0 || cross(u, e).abs() / elen > PARALLEL_SIN {
        return None;
    }
    let off_p = cross(u, sub(p, a)).abs();
    let off_q = cross(u, sub(q, a)).abs();
    if off_p > max_offset || off_q > max_offset {
        return None;
    }
    let (s0, s1) = {
        let s0 = dot(sub(p, a), u);
        let s1 = dot(sub(q, a), u);
        (s0.min(s1), s0.max(s1))
    };
    let t0 = s0.max(0.0);
    let t1 = s1.min(len);
    (t1 - t0 > 1e-6).then_some((t0, t1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance_to_segment() {
        assert!((dist_to_segment([0.5, 1.0], [0.0, 0.0], [1.0, 0.0]) - 1.0).abs() < 1e-12);
        assert!((dist_to_segment([2.0, 0.0], [0.0, 0.0], [1.0, 0.0]) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn gap_between_segments() {
        // Two doors on one wall, 0.6 m apart end to end.
        let (d, at) = segment_gap([4.0, 0.4], [4.0, 1.2], [4.0, 1.8], [4.0, 2.6]);
        assert!((d - 0.6).abs() < 1e-12 && (at[1] - 1.2).abs() < 1e-12, "{d} {at:?}");
        // Crossing: 0, at the crossing.
        let (d, at) = segment_gap([0.0, 0.0], [2.0, 2.0], [0.0, 2.0], [2.0, 0.0]);
        assert!(d.abs() < 1e-12 && (at[0] - 1.0).abs() < 1e-12 && (at[1] - 1.0).abs() < 1e-12);
        // An end of the second facing the middle of the first: the foot on the first.
        let (d, at) = segment_gap([0.0, 0.0], [2.0, 0.0], [1.0, 0.5], [1.0, 3.0]);
        assert!((d - 0.5).abs() < 1e-12 && (at[0] - 1.0).abs() < 1e-12 && at[1].abs() < 1e-12);
    }
}
