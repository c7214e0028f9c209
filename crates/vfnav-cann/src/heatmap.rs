//! Activity heat maps as pixels (the picture with its key, scale bar and caption is
//! `vfnav_eval::plot::activity_picture`; this crate draws no text).

use image::{Rgb, RgbImage};

use crate::grid::Grid;

/// A perceptual colour ramp (dark blue → teal → yellow) at `t` in [0, 1].
pub fn ramp(t: f32) -> [u8; 3] {
    const STOPS: [[f32; 3]; 5] = [
        [13.0, 8.0, 135.0],
        [84.0, 2.0, 163.0],
        [33.0, 145.0, 140.0],
        [122.0, 209.0, 81.0],
        [253.0, 231.0, 37.0],
    ];
    let t = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f32;
    let k = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - k as f32;
    let mut out = [0u8; 3];
    for c in 0..3 {
        out[c] = (STOPS[k][c] * (1.0 - f) + STOPS[k + 1][c] * f).round() as u8;
    }
    out
}

/// The activity of a grid (row-major, `grid.len()` values) as a picture, north up, `scale` pixels
/// per cell, the colour following the square root of activity / its maximum so that the tails
/// show. Cells where `mask` is false are grey. Marks: white crosses at the given points (metres).
pub fn activity_image(
    grid: &Grid,
    activity: &[f32],
    mask: Option<&[bool]>,
    scale: u32,
    marks: &[(f64, f64)],
) -> RgbImage {
    let scale = scale.max(1);
    let (w, h) = (grid.nx as u32 * scale, grid.ny as u32 * scale);
    let max = activity.iter().copied().fold(0.0f32, f32::max).max(f32::MIN_POSITIVE);
    let mut img = RgbImage::new(w, h);
    for j in 0..grid.ny {
        for i in 0..grid.nx {
            let c = j * grid.nx + i;
            let px =
                if mask.is_some_and(|m| !m[c]) { [90, 90, 90] } else { ramp((activity[c] / max).sqrt()) };
            for dy in 0..scale {
                for dx in 0..scale {
                    img.put_pixel(
                        i as u32 * scale + dx,
                        (grid.ny - 1 - j) as u32 * scale + (scale - 1 - dy),
                        Rgb(px),
                    );
                }
            }
        }
    }
    for &(x, y) in marks {
        let (ci, cj) = grid.to_cell(x, y);
        let px = ((ci + 0.5) * f64::from(scale)) as i64;
        let py = (f64::from(h) - (cj + 0.5) * f64::from(scale)) as i64;
        let arm = (3 * scale as i64).max(4);
        for d in -arm..=arm {
            for (a, b) in [(px + d, py), (px, py + d)] {
                if a >= 0 && b >= 0 && a < i64::from(w) && b < i64::from(h) {
                    img.put_pixel(a as u32, b as u32, Rgb([255, 255, 255]));
                }
            }
        }
    }
    img
}
