//! Truncated, normalized 1D Gaussian kernels: the separable factors of the excitation and
//! inhibition weights of Eq. 15.

/// Taps `k[t]` for offsets `t - r`, `t = 0..=2r`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Kernel {
    pub(crate) taps: Vec<f32>,
    pub(crate) radius: usize,
}

impl Kernel {
    /// A Gaussian of `sigma` cells whose 2D (outer-product) weights sum to `gain`, truncated where
    /// a tap falls below `cutoff` times the centre tap.
    pub(crate) fn gaussian(sigma: f32, gain: f32, cutoff: f32, dims: i32) -> Self {
        let sigma = f64::from(sigma);
        // exp(-r²/2σ²) < cutoff  ⇔  r > σ √(−2 ln cutoff)
        let radius = (sigma * (-2.0 * f64::from(cutoff).ln()).sqrt()).ceil().max(1.0) as usize;
        let raw: Vec<f64> = (0..=2 * radius)
            .map(|t| (-((t as f64 - radius as f64).powi(2)) / (2.0 * sigma * sigma)).exp())
            .collect();
        let sum: f64 = raw.iter().sum();
        // The 2D kernel is the outer product of `dims` copies: each factor carries gain^(1/dims).
        let scale = f64::from(gain).powf(1.0 / f64::from(dims)) / sum;
        Self { taps: raw.iter().map(|w| (w * scale) as f32).collect(), radius }
    }
}

/// `out[i] = Σ_t k[t] · src[i + t − r]` for `i` in `lo..hi`, taps outside `0..src.len()` reading 0.
/// A fixed tap order: the same inputs give the same bits whatever range is asked for.
#[inline]
pub(crate) fn convolve_range(src: &[f32], k: &Kernel, lo: usize, hi: usize, out: &mut [f32]) {
    let n = src.len() as isize;
    let r = k.radius as isize;
    for i in lo..hi {
        let mut acc = 0.0f32;
        for (t, w) in k.taps.iter().enumerate() {
            let s = i as isize + t as isize - r;
            if s >= 0 && s < n {
                acc += w * src[s as usize];
            }
        }
        out[i] = acc;
    }
}

/// Circular convolution of a ring: `out[i] = Σ_t k[t] · src[(i + t − r) mod n]`.
pub(crate) fn convolve_ring(src: &[f32], k: &Kernel, out: &mut [f32]) {
    let n = src.len() as isize;
    let r = k.radius as isize;
    for i in 0..src.len() {
        let mut acc = 0.0f32;
        for (t, w) in k.taps.iter().enumerate() {
            let s = (i as isize + t as isize - r).rem_euclid(n);
            acc += w * src[s as usize];
        }
        out[i] = acc;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernel_sums_to_its_gain_in_2d() {
        let k = Kernel::gaussian(1.5, 0.5, 1e-4, 2);
        let s: f32 = k.taps.iter().sum();
        assert!((s * s - 0.5).abs() < 1e-6, "{}", s * s);
        assert_eq!(k.radius, 7);
        assert!((k.taps[0] - k.taps[2 * k.radius]).abs() < 1e-12);
    }

    #[test]
    fn convolution_of_an_impulse_is_the_kernel() {
        let k = Kernel::gaussian(1.0, 1.0, 1e-3, 1);
        let mut src = vec![0.0; 21];
        src[10] = 1.0;
        let mut out = vec![0.0; 21];
        convolve_range(&src, &k, 0, 21, &mut out);
        for t in 0..=2 * k.radius {
            assert_eq!(out[10 + t - k.radius], k.taps[t]);
        }
        let mut ring = vec![0.0; 8];
        ring[0] = 1.0;
        let mut out = vec![0.0; 8];
        convolve_ring(&ring, &k, &mut out);
        assert!((out.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        assert_eq!(out[1], out[7]);
    }
}
