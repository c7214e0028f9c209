//! Drawing plans to PNG, with overlays (points, paths, heat maps) for later figures.

use std::path::Path;

use image::{Rgb, RgbImage};

use crate::building::Building;
use crate::error::{FloorPlanError, Result};
use crate::geom::{self, Point};
use crate::model::FloorPlan;
use crate::raster::GridSpec;
use crate::slab::SlabKind;

/// An RGB colour.
pub type Color = [u8; 3];

/// Colours of the plan elements.
pub mod palette {
    use super::Color;
    /// Background.
    pub const PAPER: Color = [255, 255, 255];
    /// Walls.
    pub const WALL: Color = [30, 30, 30];
    /// Windows.
    pub const WINDOW: Color = [40, 140, 230];
    /// Open doors.
    pub const DOOR: Color = [230, 130, 20];
    /// Closed doors.
    pub const DOOR_CLOSED: Color = [180, 30, 30];
    /// Ground truth.
    pub const TRUTH: Color = [0, 0, 0];
    /// Estimates.
    pub const ESTIMATE: Color = [220, 30, 30];
    /// Odometry.
    pub const ODOMETRY: Color = [30, 80, 220];
    /// Plans and paths.
    pub const PATH: Color = [20, 160, 60];

    /// A light tint for room `i`, from a fixed cycle.
    pub fn room_tint(i: usize) -> Color {
        const TINTS: [Color; 8] = [
            [255, 236, 210],
            [214, 236, 255],
            [222, 248, 214],
            [246, 220, 246],
            [255, 250, 204],
            [214, 246, 242],
            [240, 228, 214],
            [230, 230, 250],
        ];
        TINTS[i % TINTS.len()]
    }
}

/// A picture of a region of the plane at a fixed scale, to draw plans and overlays on.
#[derive(Clone, Debug)]
pub struct Canvas {
    image: RgbImage,
    x0: f64,
    y1: f64,
    px_per_m: f64,
}

impl Canvas {
    /// A white canvas covering `plan`'s bounding box plus `margin_m`, at `px_per_m`.
    pub fn for_plan(plan: &FloorPlan, px_per_m: f64, margin_m: f64) -> Self {
        let (lo, hi) = plan.bounds();
        Self::new([lo[0] - margin_m, lo[1] - margin_m], [hi[0] + margin_m, hi[1] + margin_m], px_per_m)
    }

    /// A white canvas covering the box `[lo, hi]` (metres) at `px_per_m` pixels per metre (the
    /// image is capped at 8192 pixels on a side; the scale shrinks to fit).
    pub fn new(lo: Point, hi: Point, px_per_m: f64) -> Self {
        let w_m = (hi[0] - lo[0]).max(1e-3);
        let h_m = (hi[1] - lo[1]).max(1e-3);
        let mut s = if px_per_m.is_finite() && px_per_m > 0.0 { px_per_m } else { 40.0 };
        s = s.min(8192.0 / w_m).min(8192.0 / h_m);
        let w = ((w_m * s).ceil() as u32).max(1);
        let h = ((h_m * s).ceil() as u32).max(1);
        Self { image: RgbImage::from_pixel(w, h, Rgb(palette::PAPER)), x0: lo[0], y1: hi[1], px_per_m: s }
    }

    /// The image drawn so far.
    pub fn image(&self) -> &RgbImage {
        &self.image
    }

    /// Pixels per metre.
    pub fn px_per_m(&self) -> f64 {
        self.px_per_m
    }

    /// Pixel coordinates (x right, y down, fractional) of a world point.
    pub fn to_px(&self, p: Point) -> [f64; 2] {
        [(p[0] - self.x0) * self.px_per_m, (self.y1 - p[1]) * self.px_per_m]
    }

    /// The world point at the centre of pixel (u, v).
    pub fn to_world(&self, u: u32, v: u32) -> Point {
        [self.x0 + (u as f64 + 0.5) / self.px_per_m, self.y1 - (v as f64 + 0.5) / self.px_per_m]
    }

    fn blend(&mut self, u: i64, v: i64, c: Color, alpha: f64) {
        if u < 0 || v < 0 || u >= self.image.width() as i64 || v >= self.image.height() as i64 {
            return;
        }
        let px = self.image.get_pixel_mut(u as u32, v as u32);
        for k in 0..3 {
            px.0[k] = (px.0[k] as f64 * (1.0 - alpha) + c[k] as f64 * alpha).round() as u8;
        }
    }

    /// The pixel box `[u0, u1] × [v0, v1]` cut to the image (`None` when it misses it): drawing
    /// loops cover only pixels that exist, however large the shape.
    fn clip(&self, u0: i64, u1: i64, v0: i64, v1: i64) -> Option<(i64, i64, i64, i64)> {
        let (w, h) = (i64::from(self.image.width()), i64::from(self.image.height()));
        let (u0, u1, v0, v1) = (u0.max(0), u1.min(w - 1), v0.max(0), v1.min(h - 1));
        (u0 <= u1 && v0 <= v1).then_some((u0, u1, v0, v1))
    }

    /// A filled disc of radius `r_px` pixels at world point `p`.
    pub fn disc(&mut self, p: Point, r_px: f64, c: Color) {
        let q = self.to_px(p);
        let r = r_px.max(0.5);
        let Some((u0, u1, v0, v1)) = self.clip(
            (q[0] - r).floor() as i64,
            (q[0] + r).ceil() as i64,
            (q[1] - r).floor() as i64,
            (q[1] + r).ceil() as i64,
        ) else {
            return;
        };
        for v in v0..=v1 {
            for u in u0..=u1 {
                let d = ((u as f64 + 0.5 - q[0]).powi(2) + (v as f64 + 0.5 - q[1]).powi(2)).sqrt();
                if d <= r {
                    self.blend(u, v, c, 1.0);
                }
            }
        }
    }

    /// A segment `width_px` pixels wide between world points.
    pub fn line(&mut self, a: Point, b: Point, width_px: f64, c: Color) {
        let (pa, pb) = (self.to_px(a), self.to_px(b));
        let r = (width_px * 0.5).max(0.5);
        let u0 = (pa[0].min(pb[0]) - r).floor() as i64;
        let u1 = (pa[0].max(pb[0]) + r).ceil() as i64;
        let v0 = (pa[1].min(pb[1]) - r).floor() as i64;
        let v1 = (pa[1].max(pb[1]) + r).ceil() as i64;
        let Some((u0, u1, v0, v1)) = self.clip(u0, u1, v0, v1) else { return };
        for v in v0..=v1 {
            for u in u0..=u1 {
                if geom::dist_to_segment([u as f64 + 0.5, v as f64 + 0.5], pa, pb) <= r {
                    self.blend(u, v, c, 1.0);
                }
            }
        }
    }

    /// A polyline through world points.
    pub fn polyline(&mut self, points: &[Point], width_px: f64, c: Color) {
        for w in points.windows(2) {
            self.line(w[0], w[1], width_px, c);
        }
    }

    /// A filled polygon (world points, any winding), blended with `alpha`.
    pub fn polygon(&mut self, points: &[Point], c: Color, alpha: f64) {
        if points.len() < 3 {
            return;
        }
        let px: Vec<[f64; 2]> = points.iter().map(|p| self.to_px(*p)).collect();
        let u0 = px.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min).floor() as i64;
        let u1 = px.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max).ceil() as i64;
        let v0 = px.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min).floor() as i64;
        let v1 = px.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max).ceil() as i64;
        let Some((u0, u1, v0, v1)) = self.clip(u0, u1, v0, v1) else { return };
        for v in v0..=v1 {
            for u in u0..=u1 {
                let (x, y) = (u as f64 + 0.5, v as f64 + 0.5);
                let mut inside = false;
                let mut j = px.len() - 1;
                for i in 0..px.len() {
                    let (a, b) = (px[i], px[j]);
                    if (a[1] > y) != (b[1] > y) && x < (b[0] - a[0]) * (y - a[1]) / (b[1] - a[1]) + a[0] {
                        inside = !inside;
                    }
                    j = i;
                }
                if inside {
                    self.blend(u, v, c, alpha);
                }
            }
        }
    }

    /// A cross marker.
    pub fn cross(&mut self, p: Point, size_px: f64, width_px: f64, c: Color) {
        let h = size_px / self.px_per_m * 0.5;
        self.line([p[0] - h, p[1] - h], [p[0] + h, p[1] + h], width_px, c);
        self.line([p[0] - h, p[1] + h], [p[0] + h, p[1] - h], width_px, c);
    }

    /// A grid of values (row-major on `spec`) as a heat map blended over the canvas: zero is
    /// transparent, the maximum fully coloured (black → red → yellow).
    pub fn heatmap(&mut self, spec: &GridSpec, values: &[f32], opacity: f64) {
        let max = values.iter().copied().filter(|v| v.is_finite()).fold(0.0f32, f32::max);
        if max <= 0.0 || values.len() != spec.len() {
            return;
        }
        for v in 0..self.image.height() {
            for u in 0..self.image.width() {
                let p = self.to_world(u, v);
                let Some((i, j)) = spec.locate(p) else { continue };
                let x = values[spec.index(i, j)];
                if x.is_nan() || x <= 0.0 {
                    continue;
                }
                let t = (x / max) as f64;
                let c = [(255.0 * (t * 2.0).min(1.0)) as u8, (255.0 * (t * 2.0 - 1.0).max(0.0)) as u8, 0];
                self.blend(u as i64, v as i64, c, opacity * (0.25 + 0.75 * t));
            }
        }
    }

    /// Tints every room of `building` with its colour from [`palette::room_tint`].
    pub fn rooms(&mut self, building: &Building) {
        let spec = *building.spec();
        for v in 0..self.image.height() {
            for u in 0..self.image.width() {
                let p = self.to_world(u, v);
                if let Some((i, j)) = spec.locate(p)
                    && let Some(r) = building.room_of_cell(spec.index(i, j))
                {
                    self.blend(u as i64, v as i64, palette::room_tint(r), 1.0);
                }
            }
        }
    }

    /// Draws walls, windows and doors (open doors as a thin line on the opening).
    pub fn plan(&mut self, plan: &FloorPlan) {
        for slab in crate::slab::slabs(plan) {
            let width = (2.0 * slab.half_thickness * self.px_per_m).max(1.5);
            match slab.kind {
                SlabKind::Wall => self.line(slab.a, slab.b, width, palette::WALL),
                SlabKind::Window => self.line(slab.a, slab.b, width, palette::WINDOW),
                SlabKind::Door if plan.doors[slab.index].open => {
                    self.line(slab.a, slab.b, (width * 0.35).max(1.5), palette::DOOR);
                }
                SlabKind::Door => self.line(slab.a, slab.b, width, palette::DOOR_CLOSED),
            }
        }
    }

    /// Writes the image as PNG.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        self.image
            .save_with_format(path, image::ImageFormat::Png)
            .map_err(|e| FloorPlanError::Image { path: path.to_path_buf(), message: e.to_string() })
    }
}

/// Width in pixels of `text` drawn by [`text`] at `scale`.
pub fn text_width(text: &str, scale: u32) -> u32 {
    8 * scale * text.chars().count() as u32
}

/// The 8 × 8 glyph of `ch`: ASCII, Latin-1 (×, °, ±, µ, …) and Greek (σ, θ, ω, …); a dash
/// for en and em dashes, `?` for anything else.
fn glyph(ch: char) -> [u8; 8] {
    use font8x8::legacy::{BASIC_LEGACY, GREEK_LEGACY, LATIN_LEGACY};
    let code = ch as usize;
    match code {
        0..=127 => BASIC_LEGACY[code],
        0xA0..=0xFF => LATIN_LEGACY[code - 0xA0],
        0x390..=0x3C9 => GREEK_LEGACY[code - 0x390],
        0x2013 | 0x2014 | 0x2212 => BASIC_LEGACY[b'-' as usize],
        0x2026 => [0, 0, 0, 0, 0, 0, 0x2A, 0],
        _ => BASIC_LEGACY[b'?' as usize],
    }
}

/// Draws `text` with its top-left corner at (x, y) in an embedded 8 × 8 bitmap font, each font
/// pixel `scale` pixels (ASCII, Latin-1 and Greek; other characters as `?`); clipped to the
/// image.
pub fn text(img: &mut RgbImage, x: i64, y: i64, text: &str, color: Color, scale: u32) {
    let mut cx = x;
    for ch in text.chars() {
        let glyph = glyph(ch);
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8u32 {
                if bits & (1 << col) != 0 {
                    for dy in 0..scale {
                        for dx in 0..scale {
                            let px = cx + i64::from(col * scale + dx);
                            let py = y + i64::from(row as u32 * scale + dy);
                            if px >= 0 && py >= 0 && (px as u32) < img.width() && (py as u32) < img.height() {
                                img.put_pixel(px as u32, py as u32, Rgb(color));
                            }
                        }
                    }
                }
            }
        }
        cx += 8 * i64::from(scale);
    }
}

/// A box of `color` from (x, y), `w` × `h` pixels, clipped to the image.
fn fill_box(img: &mut RgbImage, x: i64, y: i64, w: u32, h: u32, color: Color) {
    for v in y.max(0)..(y + i64::from(h)).min(i64::from(img.height())) {
        for u in x.max(0)..(x + i64::from(w)).min(i64::from(img.width())) {
            img.put_pixel(u as u32, v as u32, Rgb(color));
        }
    }
}

/// The length of a scale bar about a fifth of `width_m` wide: 1, 2 or 5 × a power of ten metres.
pub fn scale_bar_m(width_m: f64) -> f64 {
    let target = (width_m / 5.0).max(1e-3);
    let p = 10f64.powf(target.log10().floor());
    [1.0, 2.0, 5.0, 10.0].iter().map(|k| k * p).filter(|l| *l <= target * 1.5).fold(p, f64::max)
}

impl Canvas {
    /// Each room's number (its index in [`Building::rooms`], as `vfnav topo`, `vfnav plan-path`
    /// and the JSON files name it) at its anchor, on a white box.
    pub fn room_numbers(&mut self, building: &Building) {
        let scale = if self.px_per_m >= 60.0 { 2 } else { 1 };
        for r in building.rooms() {
            let s = r.id.to_string();
            let q = self.to_px(r.anchor);
            let (w, h) = (text_width(&s, scale) + 4, 8 * scale + 4);
            let (x, y) = (q[0] as i64 - i64::from(w / 2), q[1] as i64 - i64::from(h / 2));
            fill_box(&mut self.image, x, y, w, h, palette::PAPER);
            text(&mut self.image, x + 2, y + 2, &s, palette::WALL, scale);
        }
    }

    /// A scale bar in metres at the lower left corner ([`draw_scale_bar`]).
    pub fn scale_bar(&mut self) {
        draw_scale_bar(&mut self.image, self.px_per_m);
    }
}

/// A scale bar in metres at the lower left corner of `img`, drawn at `px_per_m` (a length of 1, 2
/// or 5 × a power of ten, about a fifth of the width, on a white box); nothing where it would not
/// fit.
pub fn draw_scale_bar(img: &mut RgbImage, px_per_m: f64) {
    let (w, h) = (img.width(), img.height());
    let len_m = scale_bar_m(f64::from(w) / px_per_m);
    let len_px = (len_m * px_per_m).round() as i64;
    let label = if len_m >= 1.0 { format!("{len_m} m") } else { format!("{} cm", (len_m * 100.0).round()) };
    let (x, y) = (6i64, i64::from(h) - 8);
    if len_px < 8 || i64::from(w) < len_px + 12 + i64::from(text_width(&label, 1)) || h < 24 {
        return;
    }
    fill_box(img, x - 2, y - 14, (len_px + 10) as u32 + text_width(&label, 1), 20, palette::PAPER);
    fill_box(img, x, y - 2, len_px as u32, 3, palette::WALL);
    for tx in [x, x + len_px - 2] {
        fill_box(img, tx, y - 6, 2, 8, palette::WALL);
    }
    text(img, x + len_px + 4, y - 9, &label, palette::WALL, 1);
}

/// The standard picture of a building: rooms tinted, the plan, room numbers and a scale bar, at
/// `px_per_m`.
pub fn draw_building(building: &Building, px_per_m: f64) -> Canvas {
    let mut c = Canvas::for_plan(building.plan(), px_per_m, 0.5);
    c.rooms(building);
    c.plan(building.plan());
    c.room_numbers(building);
    c.scale_bar();
    c
}

/// What each colour of a plan picture means, for a key beside it.
pub fn plan_key() -> Vec<(String, Color)> {
    vec![
        ("wall".into(), palette::WALL),
        ("open door".into(), palette::DOOR),
        ("closed door".into(), palette::DOOR_CLOSED),
        ("window".into(), palette::WINDOW),
        ("N: room number".into(), palette::WALL),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_font_draws_times_degrees_and_sigma_not_question_marks() {
        let q = glyph('?');
        for ch in ['×', '°', 'σ', 'µ', '±'] {
            assert_ne!(glyph(ch), q, "{ch}");
            assert_ne!(glyph(ch), [0; 8], "{ch}");
        }
        assert_eq!(glyph('–'), glyph('-'));
        assert_eq!(glyph('\u{4e00}'), q);
        let draw = |s: &str| {
            let mut img = RgbImage::from_pixel(16, 8, Rgb([255, 255, 255]));
            text(&mut img, 0, 0, s, [0, 0, 0], 1);
            img
        };
        assert_ne!(draw("×2"), draw("?2"));
    }
    use crate::model::{Door, Wall};

    #[test]
    fn draws_walls_where_they_are() {
        let plan = FloorPlan {
            name: "t".into(),
            walls: vec![Wall { a: [0.0, 0.0], b: [2.0, 0.0], thickness: 0.1 }],
            doors: vec![Door { a: [0.5, 0.0], b: [1.0, 0.0], open: true }],
            windows: vec![],
            rooms: vec![],
            ceiling_m: None,
        };
        let mut c = Canvas::for_plan(&plan, 50.0, 0.5);
        c.plan(&plan);
        let img = c.image();
        let at = |p: Point| {
            let q = c.to_px(p);
            img.get_pixel(q[0] as u32, q[1] as u32).0
        };
        assert_eq!(at([1.5, 0.0]), palette::WALL);
        assert_eq!(at([0.75, 0.0]), palette::DOOR);
        assert_eq!(at([1.5, 0.3]), palette::PAPER);
        let mut c2 = c.clone();
        c2.polygon(&[[0.2, 0.2], [0.4, 0.2], [0.4, 0.4]], [0, 200, 0], 1.0);
        let q = c2.to_px([0.35, 0.25]);
        assert_eq!(c2.image().get_pixel(q[0] as u32, q[1] as u32).0, [0, 200, 0]);
        let q = c2.to_px([0.25, 0.35]);
        assert_eq!(c2.image().get_pixel(q[0] as u32, q[1] as u32).0, palette::PAPER);
        let w = c.to_world(0, 0);
        assert!((w[0] + 0.5).abs() < 0.02 && (w[1] - 0.5).abs() < 0.02);
    }

    #[test]
    fn scale_bars_are_round_lengths_about_a_fifth_of_the_width() {
        assert_eq!(scale_bar_m(10.0), 2.0);
        assert_eq!(scale_bar_m(48.0), 10.0);
        assert_eq!(scale_bar_m(100.0), 20.0);
        assert_eq!(scale_bar_m(3.0), 0.5);
        let mut img = RgbImage::from_pixel(40, 12, Rgb(palette::PAPER));
        text(&mut img, 0, 0, "1 m", palette::WALL, 1);
        assert!(img.pixels().any(|p| p.0 == palette::WALL), "text drawn");
        assert_eq!(text_width("1 m", 2), 48);
    }

    /// Shapes far larger than the picture draw only the pixels that exist (a 1 km box once
    /// looped over its whole pixel box).
    #[test]
    fn huge_shapes_cover_the_canvas_without_walking_their_own_extent() {
        let plan = FloorPlan {
            name: "t".into(),
            walls: vec![Wall { a: [0.0, 0.0], b: [2.0, 0.0], thickness: 0.1 }],
            doors: vec![],
            windows: vec![],
            rooms: vec![],
            ceiling_m: None,
        };
        let mut c = Canvas::for_plan(&plan, 50.0, 0.5);
        let big = 1.0e7;
        c.polygon(&[[-big, -big], [big, -big], [big, big], [-big, big]], [0, 200, 0], 1.0);
        assert!(c.image().pixels().all(|p| p.0 == [0, 200, 0]));
        c.disc([0.0, 0.0], 1.0e9, [200, 0, 0]);
        assert!(c.image().pixels().all(|p| p.0 == [200, 0, 0]));
        c.line([-big, 0.0], [big, 0.0], 1.0e9, [0, 0, 200]);
        assert!(c.image().pixels().all(|p| p.0 == [0, 0, 200]));
        // Entirely outside: nothing drawn.
        c.disc([big, big], 3.0, [9, 9, 9]);
        assert!(c.image().pixels().all(|p| p.0 == [0, 0, 200]));
    }
}
