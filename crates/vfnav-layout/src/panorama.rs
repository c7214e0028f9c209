//! Equirectangular panoramas as 360° cameras and panorama apps write them, and the network's
//! input made from one.
//!
//! Convention: column `c` of a `W`-wide panorama looks at bearing `2π·c/W` counter-clockwise
//! (seen from above) from the heading, the renderer's convention; row `v` of `H` looks at elevation
//! `(H/2 − v − 0.5) · 180° / H` (top row up, bottom row down). A camera app's panorama whose
//! bearing grows to the right when seen from inside is this convention; one mirrored (bearing
//! growing to the left) must be flipped first.

use std::path::Path;

use vfnav_core::Image;

use crate::error::{LayoutError, Result};

/// Reads a panorama (JPEG or PNG, any size) and checks that it is 2:1.
pub fn read_panorama(path: &Path) -> Result<Image> {
    let bad = |reason: String| LayoutError::Image { path: path.to_path_buf(), reason };
    let img = image::ImageReader::open(path)
        .map_err(|e| bad(format!("cannot open: {e}")))?
        .with_guessed_format()
        .map_err(|e| bad(format!("cannot read: {e}")))?;
    let (w, h) = img.into_dimensions().map_err(|e| bad(format!("not an image: {e}")))?;
    check_aspect(w as usize, h as usize).map_err(&bad)?;
    if (w as u64) * (h as u64) > 64_000_000 {
        return Err(bad(format!("{w} × {h} pixels is more than 64 megapixels")));
    }
    let img = image::ImageReader::open(path)
        .map_err(|e| bad(format!("cannot open: {e}")))?
        .with_guessed_format()
        .map_err(|e| bad(format!("cannot read: {e}")))?
        .decode()
        .map_err(|e| bad(format!("not a JPEG or PNG image: {e}")))?
        .to_rgb8();
    Ok(Image { width: w as usize, height: h as usize, data: img.into_raw() })
}

/// Whether `w × h` is an equirectangular 2:1 panorama (within a pixel).
pub fn check_aspect(w: usize, h: usize) -> std::result::Result<(), String> {
    if h < 16 || w.abs_diff(2 * h) > 1 {
        return Err(format!(
            "is {w} × {h} pixels: an equirectangular panorama is twice as wide as high (2:1), at least 32 × 16"
        ));
    }
    Ok(())
}

/// `img` resampled to `w × h` by averaging the source pixels each target pixel covers (columns
/// wrap around).
pub fn resample(img: &Image, w: usize, h: usize) -> Image {
    let mut out = Image::new(w, h);
    if img.width == 0 || img.height == 0 || w == 0 || h == 0 {
        return out;
    }
    let (sx, sy) = (img.width as f64 / w as f64, img.height as f64 / h as f64);
    for v in 0..h {
        let (y0, y1) = ((v as f64 * sy) as usize, (((v + 1) as f64 * sy).ceil() as usize).min(img.height));
        for c in 0..w {
            let (x0, x1) = (
                (c as f64 * sx) as usize,
                (((c + 1) as f64 * sx).ceil() as usize).max((c as f64 * sx) as usize + 1),
            );
            let mut acc = [0u64; 3];
            let mut n = 0u64;
            for y in y0..y1.max(y0 + 1) {
                for x in x0..x1 {
                    let k = (y.min(img.height - 1) * img.width + x % img.width) * 3;
                    for ch in 0..3 {
                        acc[ch] += img.data[k + ch] as u64;
                    }
                    n += 1;
                }
            }
            let k = (v * w + c) * 3;
            for ch in 0..3 {
                out.data[k + ch] = (acc[ch] / n.max(1)) as u8;
            }
        }
    }
    out
}

/// The network's input: `img` resampled to `w × h`, channels first, each channel normalized to
/// zero mean and unit deviation over the image (exposure and white balance do not matter).
pub fn network_input(img: &Image, w: usize, h: usize) -> Vec<f32> {
    let r = if img.width == w && img.height == h { img.clone() } else { resample(img, w, h) };
    let n = w * h;
    let mut out = vec![0.0f32; 3 * n];
    for ch in 0..3 {
        let vals: Vec<f32> = (0..n).map(|i| r.data[i * 3 + ch] as f32).collect();
        let mean = vals.iter().sum::<f32>() / n as f32;
        let var = vals.iter().map(|x| (x - mean) * (x - mean)).sum::<f32>() / n as f32;
        let sd = var.sqrt().max(4.0);
        for (i, x) in vals.iter().enumerate() {
            out[ch * n + i] = (x - mean) / sd;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_two_to_one_is_a_panorama() {
        assert!(check_aspect(2048, 1024).is_ok());
        assert!(check_aspect(2049, 1024).is_ok());
        assert!(check_aspect(1024, 1024).is_err());
        assert!(check_aspect(8, 4).is_err());
    }

    #[test]
    fn resampling_averages_and_normalizing_centres() {
        let mut img = Image::new(4, 2);
        for (i, x) in img.data.iter_mut().enumerate() {
            *x = if (i / 3) % 2 == 0 { 0 } else { 200 };
        }
        let r = resample(&img, 2, 1);
        assert_eq!(r.pixel(0, 0), [100, 100, 100]);
        let x = network_input(&img, 4, 2);
        let mean: f32 = x[..8].iter().sum::<f32>() / 8.0;
        assert!(mean.abs() < 1e-5);
    }
}
