//! Small plots and text on images (learning curves, result figures), with an embedded 8 × 8
//! bitmap font.

use std::path::Path;

use anyhow::Context;
use image::{Rgb, RgbImage};

/// Splits `s` into lines of at most `max_chars` characters at spaces (a word longer than a line
/// is cut).
pub fn wrap(s: &str, max_chars: usize) -> Vec<String> {
    let max = max_chars.max(1);
    let mut out = Vec::new();
    let mut cur = String::new();
    for word in s.split(' ') {
        let mut word = word.to_string();
        while word.chars().count() > max {
            if !cur.is_empty() {
                out.push(std::mem::take(&mut cur));
            }
            let head: String = word.chars().take(max).collect();
            word = word.chars().skip(max).collect();
            out.push(head);
        }
        if cur.is_empty() {
            cur = word;
        } else if cur.chars().count() + 1 + word.chars().count() <= max {
            cur.push(' ');
            cur.push_str(&word);
        } else {
            out.push(std::mem::replace(&mut cur, word));
        }
    }
    if !cur.is_empty() || out.is_empty() {
        out.push(cur);
    }
    out
}

/// `img` below a white band holding `lines` (text, colour), wrapped to the picture's width, so a
/// caption never covers the picture and is never cut off.
pub fn with_legend(img: &RgbImage, lines: &[(String, [u8; 3])]) -> RgbImage {
    with_caption_and_key(img, lines, &[])
}

/// `img` below a white band: the caption `lines` (wrapped to the width), then a key of coloured
/// swatches and what each colour means (flowing onto as many rows as needed).
pub fn with_caption_and_key(
    img: &RgbImage,
    lines: &[(String, [u8; 3])],
    key: &[(String, [u8; 3])],
) -> RgbImage {
    let width = img.width().max(160);
    let chars = ((width - 12) / 8) as usize;
    let wrapped: Vec<(String, [u8; 3])> =
        lines.iter().flat_map(|(s, c)| wrap(s, chars).into_iter().map(move |l| (l, *c))).collect();
    // Lay the key out: swatch (10 px), gap, label, gap; a new row when the next one does not fit.
    // Each row: the x of each entry and the entry.
    type Row<'a> = Vec<(i64, &'a (String, [u8; 3]))>;
    let mut rows: Vec<Row<'_>> = Vec::new();
    let mut x = 6i64;
    for entry in key {
        let w = 14 + i64::from(vfnav_floorplan::text_width(&entry.0, 1)) + 12;
        if rows.is_empty() || x + w > i64::from(width) {
            rows.push(Vec::new());
            x = 6;
        }
        if let Some(r) = rows.last_mut() {
            r.push((x, entry));
        }
        x += w;
    }
    let lines_h = 12 * wrapped.len() as u32;
    let key_h = 14 * rows.len() as u32;
    let band = if lines_h + key_h == 0 { 0 } else { lines_h + key_h + 6 };
    let mut out = RgbImage::from_pixel(width, img.height() + band, Rgb([255, 255, 255]));
    image::imageops::overlay(&mut out, img, 0, i64::from(band));
    for (k, (s, color)) in wrapped.iter().enumerate() {
        text(&mut out, 6, 4 + 12 * k as i64, s, *color, 1);
    }
    for (r, row) in rows.iter().enumerate() {
        let y = 4 + i64::from(lines_h) + 14 * r as i64;
        for (x, (label, color)) in row {
            for v in 0..10 {
                for u in 0..10 {
                    let (px, py) = ((x + u) as u32, (y + v) as u32);
                    if px < out.width() && py < out.height() {
                        out.put_pixel(px, py, Rgb(*color));
                    }
                }
            }
            text(&mut out, x + 14, y + 1, label, [0, 0, 0], 1);
        }
    }
    out
}

/// Draws `text` with its top-left corner at (x, y), each font pixel `scale` pixels.
pub fn text(img: &mut RgbImage, x: i64, y: i64, text: &str, color: [u8; 3], scale: u32) {
    vfnav_floorplan::text(img, x, y, text, color, scale);
}

fn line(img: &mut RgbImage, a: (f64, f64), b: (f64, f64), color: [u8; 3]) {
    let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).max(1);
    for k in 0..=n {
        let t = k as f64 / n as f64;
        let (x, y) = (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
        for (dx, dy) in [(0, 0), (1, 0), (0, 1)] {
            let (px, py) = (x.round() as i64 + dx, y.round() as i64 + dy);
            if px >= 0 && py >= 0 && (px as u32) < img.width() && (py as u32) < img.height() {
                img.put_pixel(px as u32, py as u32, Rgb(color));
            }
        }
    }
}

/// One line of a chart.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// Colour.
    pub color: [u8; 3],
    /// (x, y) points, in order of x.
    pub points: Vec<(f64, f64)>,
}

/// The attractor network's activity over its grid as a picture people can read: the colours of
/// [`vfnav_cann::activity_image`] (north up, `scale` pixels per cell, √ of activity / its
/// maximum), a key of what they mean, a scale bar in metres and `caption` above. `mask`: cells
/// that may hold the robot (grey outside); `marks`: points in metres drawn as white crosses (for
/// example the estimate).
pub fn activity_picture(
    grid: &vfnav_cann::Grid,
    activity: &[f32],
    mask: Option<&[bool]>,
    scale: u32,
    marks: &[(f64, f64)],
    caption: &str,
) -> anyhow::Result<RgbImage> {
    if activity.len() != grid.len() || mask.is_some_and(|m| m.len() != grid.len()) {
        anyhow::bail!(
            "activity of {} cells (mask {:?}) for a grid of {} × {} = {} cells",
            activity.len(),
            mask.map(<[bool]>::len),
            grid.nx,
            grid.ny,
            grid.len()
        );
    }
    let mut img = vfnav_cann::activity_image(grid, activity, mask, scale, marks);
    vfnav_floorplan::draw_scale_bar(&mut img, f64::from(scale.max(1)) / grid.res_m);
    let ramp = vfnav_cann::ramp;
    let mut key = vec![
        ("no activity".to_string(), ramp(0.0)),
        ("1/4 of the peak".to_string(), ramp(0.5)),
        ("the peak (colour: sqrt of activity / peak)".to_string(), ramp(1.0)),
    ];
    if mask.is_some() {
        key.push(("outside the building".to_string(), [90, 90, 90]));
    }
    if !marks.is_empty() {
        key.push(("+ marked point".to_string(), [255, 255, 255]));
    }
    let lines = if caption.is_empty() { vec![] } else { vec![(caption.to_string(), [0, 0, 0])] };
    Ok(with_caption_and_key(&img, &lines, &key))
}

/// A line chart with axes, tick values, a title and a legend, written as PNG.
pub fn line_chart(
    title: &str,
    x_label: &str,
    series: &[Series],
    y_range: Option<(f64, f64)>,
    path: &Path,
) -> anyhow::Result<()> {
    let (w, h) = (900u32, 520u32);
    let (left, right, top, bottom) = (70.0, 20.0, 40.0, 60.0);
    let mut img = RgbImage::from_pixel(w, h, Rgb([255, 255, 255]));
    let all: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    let (x0, x1) = all.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| (a.0.min(p.0), a.1.max(p.0)));
    let (mut y0, mut y1) = y_range.unwrap_or_else(|| {
        all.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| (a.0.min(p.1), a.1.max(p.1)))
    });
    let (x0, x1) = if x0.is_finite() && x1 > x0 { (x0, x1) } else { (0.0, 1.0) };
    if !(y0.is_finite() && y1 > y0) {
        (y0, y1) = (0.0, 1.0);
    }
    let pw = w as f64 - left - right;
    let ph = h as f64 - top - bottom;
    let to_px = |x: f64, y: f64| (left + (x - x0) / (x1 - x0) * pw, top + (1.0 - (y - y0) / (y1 - y0)) * ph);
    let grey = [200, 200, 200];
    let black = [0, 0, 0];
    for k in 0..=4 {
        let fy = y0 + (y1 - y0) * k as f64 / 4.0;
        let (_, py) = to_px(x0, fy);
        line(&mut img, (left, py), (left + pw, py), grey);
        text(&mut img, 4, py as i64 - 4, &format!("{fy:>7.2}"), black, 1);
        let fx = x0 + (x1 - x0) * k as f64 / 4.0;
        let (px, _) = to_px(fx, y0);
        line(&mut img, (px, top), (px, top + ph), grey);
        let label = if x1.abs() >= 1e4 { format!("{:.0}k", fx / 1e3) } else { format!("{fx:.1}") };
        // Centred on its tick, kept inside the picture (the last one used to run off the edge).
        let lw = i64::from(vfnav_floorplan::text_width(&label, 1));
        let lx = (px as i64 - lw / 2).clamp(0, (i64::from(w) - lw - 2).max(0));
        text(&mut img, lx, (top + ph + 8.0) as i64, &label, black, 1);
    }
    line(&mut img, (left, top + ph), (left + pw, top + ph), black);
    line(&mut img, (left, top), (left, top + ph), black);
    text(&mut img, left as i64, 12, title, black, 2);
    text(&mut img, (left + pw / 2.0) as i64 - 40, h as i64 - 22, x_label, black, 1);
    for s in series {
        for p in s.points.windows(2) {
            line(&mut img, to_px(p[0].0, p[0].1), to_px(p[1].0, p[1].1), s.color);
        }
        if s.points.len() == 1 {
            let (px, py) = to_px(s.points[0].0, s.points[0].1);
            line(&mut img, (px - 3.0, py), (px + 3.0, py), s.color);
        }
    }
    // The key goes in a band above the chart, where no curve can cover it.
    let key: Vec<(String, [u8; 3])> = series.iter().map(|s| (s.name.clone(), s.color)).collect();
    with_caption_and_key(&img, &[], &key)
        .save_with_format(path, image::ImageFormat::Png)
        .with_context(|| format!("writing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The activity picture carries its key and scale bar above and beside the heat map, which
    /// keeps its pixels; a wrong-sized activity is refused.
    #[test]
    fn the_activity_picture_has_a_key_and_a_scale_bar() {
        let g = vfnav_cann::Grid { x0: 0.0, y0: 0.0, res_m: 0.5, nx: 40, ny: 30 };
        let mut a = vec![0.0f32; g.len()];
        a[15 * 40 + 20] = 1.0;
        let raw = vfnav_cann::activity_image(&g, &a, None, 4, &[]);
        let img = activity_picture(&g, &a, None, 4, &[(10.0, 7.5)], "step 3").unwrap();
        let band = img.height() - raw.height();
        assert!(band >= 26, "caption and key band of {band} px");
        // The key shows the ramp's ends and the mark's white.
        let top: Vec<[u8; 3]> = (0..band)
            .flat_map(|y| (0..img.width()).map(move |x| (x, y)))
            .map(|(x, y)| img.get_pixel(x, y).0)
            .collect();
        for c in [vfnav_cann::ramp(0.0), vfnav_cann::ramp(1.0)] {
            assert!(top.contains(&c), "key lacks {c:?}");
        }
        // The scale bar (the plans' wall colour) sits at the lower left of the heat map, which has
        // none of that colour.
        let bar = vfnav_floorplan::palette::WALL;
        assert!(raw.pixels().all(|p| p.0 != bar));
        let h = img.height();
        assert!((h - 12..h).any(|y| (6..20).any(|x| img.get_pixel(x, y).0 == bar)));
        assert!(activity_picture(&g, &a[1..], None, 4, &[], "").is_err());
    }

    /// Tick values stay inside the picture: the last one, at the right edge, used to be cut off.
    #[test]
    fn the_last_tick_value_is_not_cut_off() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.png");
        let s =
            Series { name: "s".into(), color: [200, 30, 30], points: vec![(1e3, 0.1), (17_498_000.0, 0.9)] };
        line_chart("T", "x", &[s], Some((0.0, 1.0)), &path).unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        let w = img.width();
        for x in w - 2..w {
            for y in 0..img.height() {
                assert_eq!(img.get_pixel(x, y).0, [255, 255, 255], "ink at ({x}, {y})");
            }
        }
    }

    #[test]
    fn a_legend_sits_above_the_picture_not_on_it() {
        let img = RgbImage::from_pixel(200, 50, Rgb([10, 20, 30]));
        let out = with_legend(&img, &[("one".into(), [255, 0, 0]), ("two".into(), [0, 0, 255])]);
        assert_eq!((out.width(), out.height()), (200, 50 + 30));
        // The picture is intact below the band; the text is in the band.
        assert!((0..50).all(|y| (0..200).all(|x| out.get_pixel(x, 30 + y).0 == [10, 20, 30])));
        assert!(out.pixels().take(200 * 30).any(|p| p.0 == [255, 0, 0]));
        assert!(out.pixels().take(200 * 30).any(|p| p.0 == [0, 0, 255]));
        assert_eq!(with_legend(&img, &[]).dimensions(), img.dimensions());
    }

    #[test]
    fn chart_draws_series_and_text() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.png");
        let s = Series { name: "a".into(), color: [255, 0, 0], points: vec![(0.0, 0.0), (1.0, 1.0)] };
        line_chart("T", "x", &[s], Some((0.0, 1.0)), &p).unwrap();
        let img = image::open(&p).unwrap().to_rgb8();
        let red = img.pixels().filter(|px| px.0 == [255, 0, 0]).count();
        assert!(red > 500, "{red} red pixels");
        let black = img.pixels().filter(|px| px.0 == [0, 0, 0]).count();
        assert!(black > 1000, "axes and text: {black}");
        // The key is in a band above the chart's 520 rows: a swatch of the series' colour there.
        let band = img.height() - 520;
        assert!(band > 0);
        assert!((0..band).any(|y| (0..img.width()).any(|x| img.get_pixel(x, y).0 == [255, 0, 0])));
    }
}
