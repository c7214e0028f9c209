//! What real rooms have and renders lack, painted into a labelled training panorama where it
//! cannot change the labels: furniture in front of the floor boundary (the boundary stays where
//! it is behind it, as layout estimators learn it), pictures, screens, windows and curtains on
//! the walls between the two boundaries, rugs on the floor and lights on the ceiling, the blurred
//! patch a 360° camera stitches over its tripod and the zenith, and colour changes (grey, swapped
//! channels). Each thing follows the two boundaries column by column, so a piece drawn in front
//! of a wall never reaches above the ceiling's boundary and a rug never reaches the floor's.

use rand::Rng;
use vfnav_core::Image;

/// The boundary rows of a `width × height` panorama of 180° elevation: per pixel column, the row
/// (fractional) of the floor boundary and of the ceiling boundary, from per-column elevations of
/// `cols` output columns (`labels[c]` floor, `labels[cols + c]` ceiling, radians).
fn boundary_rows(labels: &[f32], cols: usize, width: usize, height: usize) -> Vec<(f32, f32)> {
    let row = |e: f32| (0.5 - e / std::f32::consts::PI) * height as f32 - 0.5;
    (0..width)
        .map(|x| {
            let c = (x * cols / width).min(cols - 1);
            (row(labels[c]), row(labels[cols + c]))
        })
        .collect()
}

/// A random colour: mostly muted (fabrics, woods, paints), sometimes saturated.
fn colour(rng: &mut impl Rng) -> [f32; 3] {
    let v: f32 = rng.random_range(0.08..0.95);
    let s: f32 = if rng.random_bool(0.8) { rng.random_range(0.0..0.35) } else { rng.random_range(0.35..0.9) };
    let hue: f32 = rng.random_range(0.0..6.0);
    let f = |k: f32| {
        let k = (k + hue) % 6.0;
        let t = (k.min(4.0 - k).clamp(0.0, 1.0)) * s;
        v * (1.0 - t)
    };
    [f(5.0) * 255.0, f(3.0) * 255.0, f(1.0) * 255.0]
}

/// How a painted piece's surface varies.
#[derive(Clone, Copy)]
enum Surface {
    Plain,
    /// Horizontal lines every `period` rows (drawers, shelves, slats).
    Rows {
        period: f32,
        depth: f32,
    },
    /// Vertical lines every `period` columns (books, curtains, wardrobe doors).
    Cols {
        period: f32,
        depth: f32,
    },
    /// Grain: noise.
    Grain {
        amount: f32,
    },
}

fn surface(rng: &mut impl Rng) -> Surface {
    match rng.random_range(0..5) {
        0 => Surface::Rows { period: rng.random_range(2.0..9.0), depth: rng.random_range(0.1..0.5) },
        1 => Surface::Cols { period: rng.random_range(2.0..8.0), depth: rng.random_range(0.1..0.5) },
        2 => Surface::Grain { amount: rng.random_range(4.0..30.0) },
        _ => Surface::Plain,
    }
}

/// A piece to paint over columns `x0 .. x0 + w` (wrapping), from row `top(x)` to `bottom(x)`.
struct Piece {
    colour: [f32; 3],
    surface: Surface,
    /// Brightness change from the top to the bottom of the piece (shading).
    shade: f32,
    /// Whether its outline is drawn darker.
    outline: bool,
}

impl Piece {
    fn random(rng: &mut impl Rng) -> Self {
        Self {
            colour: colour(rng),
            surface: surface(rng),
            shade: rng.random_range(-0.35..0.25),
            outline: rng.random_bool(0.4),
        }
    }

    fn paint(
        &self,
        img: &mut Image,
        x0: usize,
        w: usize,
        rng: &mut impl Rng,
        span: &dyn Fn(usize) -> Option<(f32, f32)>,
    ) {
        let (width, height) = (img.width, img.height);
        for dx in 0..w {
            let x = (x0 + dx) % width;
            let Some((top, bottom)) = span(x) else { continue };
            let (t, b) = (top.max(0.0).round() as usize, (bottom.min(height as f32 - 1.0)).round() as usize);
            if b <= t {
                continue;
            }
            for v in t..=b {
                let f = (v - t) as f32 / (b - t).max(1) as f32;
                let mut k = 1.0 + self.shade * f;
                match self.surface {
                    Surface::Plain => {}
                    Surface::Rows { period, depth } => {
                        if ((v - t) as f32 % period) < 1.0 {
                            k *= 1.0 - depth;
                        }
                    }
                    Surface::Cols { period, depth } => {
                        if (dx as f32 % period) < 1.0 {
                            k *= 1.0 - depth;
                        }
                    }
                    Surface::Grain { amount } => k += amount * (rng.random::<f32>() - 0.5) / 128.0,
                }
                if self.outline && (v == t || v == b || dx == 0 || dx + 1 == w) {
                    k *= 0.5;
                }
                let i = (v * width + x) * 3;
                for ch in 0..3 {
                    img.data[i + ch] = (self.colour[ch] * k).round().clamp(0.0, 255.0) as u8;
                }
            }
        }
    }
}

/// Paints clutter into `img` (an equirectangular panorama of 180° elevation whose per-column
/// layout is `labels`, as the trainer has it: `cols` floor elevations, then `cols` ceiling ones).
/// The labels stay true: see the module docs.
/// `furniture`: whether to paint furniture pieces over the floor boundary too.
pub fn paint(img: &mut Image, labels: &[f32], cols: usize, furniture: bool, rng: &mut impl Rng) {
    let (w, h) = (img.width, img.height);
    if w < 8 || h < 8 || labels.len() != 2 * cols || cols == 0 {
        return;
    }
    let rows = boundary_rows(labels, cols, w, h);
    let deg = w as f32 / 360.0;
    // Rugs: below the floor boundary, clear of it.
    for _ in 0..rng.random_range(0..3) {
        let (x0, pw) = (rng.random_range(0..w), (rng.random_range(20.0..140.0) * deg) as usize);
        let (a, b) = (rng.random_range(0.15..0.6f32), rng.random_range(0.1..0.5f32));
        let piece = Piece { outline: rng.random_bool(0.5), ..Piece::random(rng) };
        piece.paint(img, x0, pw, rng, &|x| {
            let f = rows[x].0;
            let top = f + 2.0 + a * (h as f32 - f);
            Some((top, top + b * (h as f32 - top)))
        });
    }
    // On the walls: pictures, screens, bright windows, curtains, between the two boundaries.
    for _ in 0..rng.random_range(0..5) {
        let (x0, pw) = (rng.random_range(0..w), (rng.random_range(3.0..45.0) * deg) as usize);
        let curtain = rng.random_bool(0.2);
        let (a, b) = if curtain {
            (rng.random_range(0.03..0.15f32), rng.random_range(0.75..0.95f32))
        } else {
            (rng.random_range(0.1..0.5f32), rng.random_range(0.1..0.45f32))
        };
        let mut piece = Piece::random(rng);
        if !curtain && rng.random_bool(0.25) {
            // A screen or a window burnt out by the sun.
            piece.colour = if rng.random_bool(0.5) { [12.0; 3] } else { [250.0, 250.0, 248.0] };
            piece.surface = Surface::Plain;
        } else if curtain {
            piece.surface =
                Surface::Cols { period: rng.random_range(2.0..6.0), depth: rng.random_range(0.1..0.3) };
        }
        piece.paint(img, x0, pw, rng, &|x| {
            let (f, c) = rows[x];
            let span = f - c;
            if span < 6.0 {
                return None;
            }
            let top = c + 1.0 + a * span;
            Some((top, (top + b * span).min(f - 2.0)))
        });
    }
    // Furniture: in front of the floor boundary, its top above it, never above the ceiling's.
    for _ in 0..if furniture { rng.random_range(0..6) } else { 0 } {
        let (x0, pw) = (rng.random_range(0..w), (rng.random_range(6.0..80.0) * deg) as usize);
        let (rise, reach) = (rng.random_range(0.05..0.75f32), rng.random_range(0.15..1.0f32));
        let wobble = rng.random_range(0.0..0.15f32);
        let phase = rng.random_range(0.0..std::f32::consts::TAU);
        let piece = Piece::random(rng);
        piece.paint(img, x0, pw, rng, &|x| {
            let (f, c) = rows[x];
            let span = (f - c).max(0.0);
            let r = (rise + wobble * (phase + x as f32 * 0.05).sin()).clamp(0.02, 0.85);
            let top = (f - r * span).max(c + 2.0);
            Some((top, f + reach * (h as f32 - f)))
        });
    }
    // Ceiling lights and vents: above the ceiling boundary.
    for _ in 0..rng.random_range(0..5) {
        let x = rng.random_range(0..w);
        let c = rows[x].1;
        if c < 8.0 {
            continue;
        }
        // Centre at least 6 rows above the boundary: the disc (≤ 3 rows) stays above it.
        let v = rng.random_range(0.0..c - 6.0);
        let r = rng.random_range(0.6..2.5f32);
        let bright = rng.random_bool(0.8);
        let col: [u8; 3] = if bright { [255, 252, rng.random_range(220..=255)] } else { [60, 60, 64] };
        for dv in -3i64..=3 {
            for dx in -3i64..=3 {
                if ((dv * dv + dx * dx) as f32) <= r * r {
                    let vv = (v as i64 + dv).max(0) as usize;
                    let xx = (x as i64 + dx).rem_euclid(w as i64) as usize;
                    let i = (vv * w + xx) * 3;
                    img.data[i..i + 3].copy_from_slice(&col);
                }
            }
        }
    }
    // The stitched patch over the tripod (bottom) and at the zenith: rows smeared to a blur.
    if rng.random_bool(0.5) {
        let from = (h as f32 * rng.random_range(0.8..0.93f32)) as usize;
        smear(img, from..h, from.saturating_sub(1), rng.random_range(0.4..1.0));
    }
    if rng.random_bool(0.3) {
        let to = (h as f32 * rng.random_range(0.04..0.12f32)) as usize;
        smear(img, 0..to, to, rng.random_range(0.4..1.0));
    }
    // Colour: grey, or channels swapped.
    if rng.random_bool(0.15) {
        for p in img.data.chunks_exact_mut(3) {
            let g = ((p[0] as u32 * 30 + p[1] as u32 * 59 + p[2] as u32 * 11) / 100) as u8;
            p.copy_from_slice(&[g, g, g]);
        }
    } else if rng.random_bool(0.2) {
        let perm = [[1, 0, 2], [2, 1, 0], [0, 2, 1], [1, 2, 0], [2, 0, 1]][rng.random_range(0..5)];
        for p in img.data.chunks_exact_mut(3) {
            let q = [p[0], p[1], p[2]];
            for k in 0..3 {
                p[k] = q[perm[k]];
            }
        }
    }
}

/// Replaces `rows` by row `src` blurred along the columns (a 1/8-wide box), blended towards
/// its mean colour by `flat`.
fn smear(img: &mut Image, rows: std::ops::Range<usize>, src: usize, flat: f32) {
    let (w, h) = (img.width, img.height);
    if src >= h || w == 0 {
        return;
    }
    let line: Vec<[f32; 3]> =
        (0..w).map(|x| std::array::from_fn(|ch| img.data[(src * w + x) * 3 + ch] as f32)).collect();
    let mean: [f32; 3] = std::array::from_fn(|ch| line.iter().map(|p| p[ch]).sum::<f32>() / w as f32);
    let r = (w / 16).max(1) as i64;
    let blurred: Vec<[f32; 3]> = (0..w as i64)
        .map(|x| {
            let mut acc = [0.0f32; 3];
            for d in -r..=r {
                let p = line[(x + d).rem_euclid(w as i64) as usize];
                for ch in 0..3 {
                    acc[ch] += p[ch];
                }
            }
            acc.map(|a| a / (2 * r + 1) as f32)
        })
        .collect();
    for v in rows {
        for x in 0..w {
            let i = (v * w + x) * 3;
            for ch in 0..3 {
                img.data[i + ch] = (blurred[x][ch] * (1.0 - flat) + mean[ch] * flat).round() as u8;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn clutter_changes_the_picture_but_leaves_the_ceiling_boundary_alone() {
        // A grey panorama, floor boundary at −30°, ceiling boundary at +20° (row 49.3): the two
        // rows just above the ceiling boundary are no piece's (lights stay 3 rows above it, wall
        // pieces start below it, and grey stays grey whatever happens to the colours).
        let (w, h, cols) = (256, 128, 64);
        let mut labels = vec![(-30f32).to_radians(); cols];
        labels.extend(vec![20f32.to_radians(); cols]);
        let rows = boundary_rows(&labels, cols, w, h);
        assert!((rows[0].0 - 84.8).abs() < 0.5 && (rows[0].1 - 49.3).abs() < 0.5, "{:?}", rows[0]);
        let mut changed = 0;
        for seed in 0..40 {
            let mut img = Image::new(w, h);
            img.data.iter_mut().for_each(|x| *x = 100);
            let before = img.clone();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            paint(&mut img, &labels, cols, true, &mut rng);
            if img != before {
                changed += 1;
            }
            for v in 47..49 {
                let row = &img.data[v * w * 3..(v + 1) * w * 3];
                assert!(row.iter().all(|&x| x == 100), "seed {seed}: row {v} painted");
            }
        }
        assert!(changed >= 30, "{changed} of 40 pictures changed");
    }
}
