//! The score map's dot products of bfloat16 map rows with f32 query rows: eight running sums,
//! with an AVX2 version where the CPU has it (checked at run time). The AVX2 version does the
//! same operations in the same order as the portable one (eight lanes, a multiply then an add
//! per lane, no fused multiply-add, the lanes summed left to right, then the tail), so both give
//! the same bits (tested): scores, and every result built on them, do not depend on the CPU. The
//! compiler does not vectorize the portable loop well for the bfloat16 widening (scalar loads
//! and inserts; docs/BENCHMARKS.md).

use half::bf16;

/// A bfloat16 as f32 (exact: its 16 bits are the high half of the f32).
#[inline(always)]
pub(crate) fn widen(b: bf16) -> f32 {
    f32::from_bits(u32::from(b.to_bits()) << 16)
}

/// `(⟨a, x⟩, ⟨a, y⟩)` (each over the shorter length), reading `a` once; each equal to
/// [`portable::dot`]'s bit for bit.
#[inline]
pub(crate) fn dot2(a: &[bf16], x: &[f32], y: &[f32]) -> (f32, f32) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: `avx2::dot2` needs AVX2, which the CPU was just found to have.
        #[allow(unsafe_code)]
        return unsafe { avx2::dot2(a, x, y) };
    }
    (portable::dot(a, x), portable::dot(a, y))
}

pub(crate) mod portable {
    use super::widen;
    use half::bf16;

    /// The reference: eight running sums over chunks of eight, summed in order, plus the tail.
    pub(crate) fn dot(a: &[bf16], x: &[f32]) -> f32 {
        let m = a.len().min(x.len());
        let (a, x) = (&a[..m], &x[..m]);
        let mut acc = [0.0f32; 8];
        let (ac, xc) = (a.chunks_exact(8), x.chunks_exact(8));
        let tail = tail_dot(ac.remainder(), xc.remainder());
        for (a8, x8) in ac.zip(xc) {
            for l in 0..8 {
                acc[l] += widen(a8[l]) * x8[l];
            }
        }
        acc.iter().sum::<f32>() + tail
    }

    /// The part after the last full chunk of eight.
    #[inline(always)]
    pub(crate) fn tail_dot(a: &[bf16], x: &[f32]) -> f32 {
        a.iter().zip(x).map(|(&a, x)| widen(a) * x).sum()
    }
}

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod avx2 {
    use super::portable::tail_dot;
    use half::bf16;
    use std::arch::x86_64::{
        __m128i, __m256, _mm_loadu_si128, _mm256_add_ps, _mm256_castsi256_ps, _mm256_cvtepu16_epi32,
        _mm256_loadu_ps, _mm256_mul_ps, _mm256_setzero_ps, _mm256_slli_epi32, _mm256_storeu_ps,
    };

    /// Eight bfloat16s at `a` widened to f32.
    ///
    /// # Safety
    /// `a` must point to eight readable bfloat16s; the CPU must have AVX2.
    #[inline(always)]
    unsafe fn widen8(a: *const bf16) -> __m256 {
        // SAFETY: the caller's contract; bf16 is a u16, unaligned loads are allowed.
        unsafe {
            _mm256_castsi256_ps(_mm256_slli_epi32(
                _mm256_cvtepu16_epi32(_mm_loadu_si128(a.cast::<__m128i>())),
                16,
            ))
        }
    }

    /// The lanes summed left to right, as the portable code's `acc.iter().sum()`.
    #[inline(always)]
    fn lane_sum(v: __m256) -> f32 {
        let mut lanes = [0.0f32; 8];
        // SAFETY: `lanes` holds eight f32s.
        unsafe { _mm256_storeu_ps(lanes.as_mut_ptr(), v) };
        lanes.iter().sum::<f32>()
    }

    /// Two of [`super::portable::dot`] in AVX2 registers, over one pass of `a`.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn dot2(a: &[bf16], x: &[f32], y: &[f32]) -> (f32, f32) {
        let (mx, my) = (a.len().min(x.len()), a.len().min(y.len()));
        if mx != my {
            return (super::portable::dot(a, x), super::portable::dot(a, y));
        }
        let full = mx / 8 * 8;
        let (mut ax, mut ay) = (_mm256_setzero_ps(), _mm256_setzero_ps());
        let mut k = 0;
        while k < full {
            // SAFETY: k + 8 ≤ mx ≤ all three lengths.
            unsafe {
                let w = widen8(a.as_ptr().add(k));
                ax = _mm256_add_ps(ax, _mm256_mul_ps(w, _mm256_loadu_ps(x.as_ptr().add(k))));
                ay = _mm256_add_ps(ay, _mm256_mul_ps(w, _mm256_loadu_ps(y.as_ptr().add(k))));
            }
            k += 8;
        }
        (
            lane_sum(ax) + tail_dot(&a[full..mx], &x[full..mx]),
            lane_sum(ay) + tail_dot(&a[full..mx], &y[full..mx]),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn the_dispatched_dot_products_equal_the_portable_ones_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for len in [0, 1, 7, 8, 9, 16, 31, 128, 130] {
            for _ in 0..50 {
                let a: Vec<bf16> = (0..len).map(|_| bf16::from_f32(rng.random_range(-1.0..1.0))).collect();
                let x: Vec<f32> = (0..len).map(|_| rng.random_range(-1.0..1.0)).collect();
                let y: Vec<f32> = (0..len).map(|_| rng.random_range(-1e3..1e3)).collect();
                let want = (portable::dot(&a, &x), portable::dot(&a, &y));
                let got = dot2(&a, &x, &y);
                assert_eq!(
                    (got.0.to_bits(), got.1.to_bits()),
                    (want.0.to_bits(), want.1.to_bits()),
                    "len {len}"
                );
            }
        }
        // Against f64 sums: the portable code is a dot product.
        let a: Vec<bf16> = (0..100).map(|k| bf16::from_f32(k as f32 / 64.0)).collect();
        let x: Vec<f32> = (0..100).map(|k| 1.0 - k as f32 / 100.0).collect();
        let exact: f64 = a.iter().zip(&x).map(|(&a, &x)| f64::from(widen(a)) * f64::from(x)).sum();
        assert!((f64::from(dot2(&a, &x, &x).0) - exact).abs() < 1e-4 * exact.abs());
    }
}
