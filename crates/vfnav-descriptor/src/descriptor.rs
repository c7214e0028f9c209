//! Circular descriptors (Eq. 1), similarity (Eq. 2), rotation (Eq. 3), and the score map (Eq. 5,
//! 6) with its grid and head-direction reductions (Eq. 12, 17); the map side, which computes
//! score maps through the DFT of the segment axis, is [`crate::MapDescriptors`].
//!
//! Conventions: segment k of an image descriptor covers bearings [2πk/V, 2π(k+1)/V) counter-
//! clockwise from the robot's heading; segment k of a map descriptor covers world bearings
//! [2πk/V, 2π(k+1)/V) from +x. A robot with yaw 2πs/V sees in its segment k what the map holds in
//! segment k + s, so `R(F_map, 2πs/V)` (Eq. 3) matches the image and the score map peaks at
//! rotation index k = s.

use serde::{Deserialize, Serialize};
use vfnav_floorplan::GridSpec;

use crate::error::{DescriptorError, Result};

/// Segments per descriptor (paper §5.2).
pub const V: usize = 16;
/// Floats per segment (paper §5.2).
pub const D: usize = 128;

/// A circular descriptor: `v` segments of `d` floats, row-major (`data[k * d + i]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Descriptor {
    /// Segments.
    pub v: usize,
    /// Floats per segment.
    pub d: usize,
    /// `v × d` values.
    pub data: Vec<f32>,
}

impl Descriptor {
    /// Wraps `data` (`v × d` values); fails on a wrong length or non-finite values.
    pub fn new(v: usize, d: usize, data: Vec<f32>) -> Result<Self> {
        if v == 0 || d == 0 || data.len() != v * d {
            return Err(DescriptorError::Shape {
                what: "descriptor",
                expected: format!("{v} x {d}"),
                got: data.len(),
            });
        }
        if data.iter().any(|x| !x.is_finite()) {
            return Err(DescriptorError::NonFinite { what: "descriptor" });
        }
        Ok(Self { v, d, data })
    }

    /// Segment `k`.
    pub fn segment(&self, k: usize) -> &[f32] {
        &self.data[k * self.d..(k + 1) * self.d]
    }

    /// `R(F, 2πs/V)` (Eq. 3): segment k of the result is segment `(k + s) mod V` of `self`.
    pub fn rotate(&self, s: usize) -> Self {
        let mut data = Vec::with_capacity(self.data.len());
        for k in 0..self.v {
            data.extend_from_slice(self.segment((k + s) % self.v));
        }
        Self { v: self.v, d: self.d, data }
    }

    /// Every segment scaled to unit length (zero segments stay zero).
    pub fn normalized(&self) -> Self {
        let mut out = self.clone();
        normalize_segments(&mut out.data, self.d);
        out
    }
}

/// Scales every `d`-float segment of `data` to unit length in place.
pub fn normalize_segments(data: &mut [f32], d: usize) {
    for seg in data.chunks_exact_mut(d) {
        let n = seg.iter().map(|x| x * x).sum::<f32>().sqrt();
        if n > 1e-12 {
            for x in seg {
                *x /= n;
            }
        }
    }
}

fn cosine(a: &[f32], b: &[f32]) -> f32 {
    let (mut ab, mut aa, mut bb) = (0.0f32, 0.0f32, 0.0f32);
    for (x, y) in a.iter().zip(b) {
        ab += x * y;
        aa += x * x;
        bb += y * y;
    }
    if aa <= 1e-24 || bb <= 1e-24 { 0.0 } else { ab / (aa.sqrt() * bb.sqrt()) }
}

/// Eq. 2: the mean cosine over segments, mapped to [0, 1]. Shapes must match.
pub fn similarity(a: &Descriptor, b: &Descriptor) -> Result<f32> {
    if a.v != b.v || a.d != b.d {
        return Err(DescriptorError::Shape {
            what: "similarity operands",
            expected: format!("{} x {}", a.v, a.d),
            got: b.v * b.d,
        });
    }
    let sum: f32 = (0..a.v).map(|k| cosine(a.segment(k), b.segment(k))).sum();
    Ok(sum / (2.0 * a.v as f32) + 0.5)
}

/// A score map (Eq. 5): `values[cell * v + k]` = `S_similar(F_I, R(F_m(cell), 2πk/V))` for
/// every cell of the grid, 0 for cells that are not sample points (walls, outside).
#[derive(Clone, Debug)]
pub struct ScoreMap {
    /// The grid (0.1 m).
    pub spec: GridSpec,
    /// Rotations.
    pub v: usize,
    /// `nx · ny · v` values, row-major by cell then rotation.
    pub values: Vec<f32>,
    /// The cells `[i0, i1, j0, j1]` outside of which `values` are 0, as this crate's methods
    /// last wrote them (`None`: anywhere), so that scoring a window clears only the previous
    /// window, not the whole plan: the cost of a tracking step follows its window, not the
    /// floor's area. Values written by hand are not tracked: start from
    /// [`ScoreMap::zeros`] again after that.
    pub(crate) written: Option<[usize; 4]>,
}

impl PartialEq for ScoreMap {
    fn eq(&self, other: &Self) -> bool {
        self.spec == other.spec && self.v == other.v && self.values == other.values
    }
}

impl ScoreMap {
    /// An all-zero map.
    pub fn zeros(spec: GridSpec, v: usize) -> Self {
        Self { spec, v, values: vec![0.0; spec.len() * v], written: Some([0; 4]) }
    }

    /// Sets every value to 0, touching only the cells written since the map was last known to
    /// be zero.
    pub(crate) fn clear(&mut self) {
        let (nx, v) = (self.spec.nx, self.v);
        match self.written {
            None => self.values.iter_mut().for_each(|x| *x = 0.0),
            Some([i0, i1, j0, j1]) => {
                for j in j0..j1 {
                    self.values[(j * nx + i0) * v..(j * nx + i1) * v].iter_mut().for_each(|x| *x = 0.0);
                }
            }
        }
        self.written = Some([0; 4]);
    }

    /// Eq. 12: the best rotation per cell.
    pub fn grid_scores(&self) -> Vec<f32> {
        self.values.chunks_exact(self.v).map(|c| c.iter().copied().fold(0.0, f32::max)).collect()
    }

    /// Eq. 17: per rotation, the best score over cells with |i − i_est| < th and |j − j_est| < th
    /// (cells, fractional centre allowed).
    pub fn heading_scores(&self, i_est: f64, j_est: f64, th: f64) -> Vec<f32> {
        let mut out = vec![0.0f32; self.v];
        let s = &self.spec;
        let i0 = (i_est - th).floor().max(0.0) as usize;
        let j0 = (j_est - th).floor().max(0.0) as usize;
        let i1 = ((i_est + th).ceil().max(0.0) as usize).min(s.nx.saturating_sub(1));
        let j1 = ((j_est + th).ceil().max(0.0) as usize).min(s.ny.saturating_sub(1));
        for j in j0..=j1 {
            for i in i0..=i1 {
                if (i as f64 - i_est).abs() < th && (j as f64 - j_est).abs() < th {
                    let c = &self.values[s.index(i, j) * self.v..(s.index(i, j) + 1) * self.v];
                    for k in 0..self.v {
                        out[k] = out[k].max(c[k]);
                    }
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random(v: usize, d: usize, rng: &mut ChaCha8Rng) -> Descriptor {
        Descriptor::new(v, d, (0..v * d).map(|_| rng.random_range(-1.0..1.0)).collect()).unwrap()
    }

    #[test]
    fn similarity_range_and_identity() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        for _ in 0..50 {
            let a = random(V, D, &mut rng);
            let b = random(V, D, &mut rng);
            let s = similarity(&a, &b).unwrap();
            assert!((0.0..=1.0).contains(&s));
            assert!((similarity(&a, &a).unwrap() - 1.0).abs() < 1e-5);
        }
        let a = random(V, D, &mut rng);
        let neg = Descriptor::new(V, D, a.data.iter().map(|x| -x).collect()).unwrap();
        assert!(similarity(&a, &neg).unwrap().abs() < 1e-5, "opposite descriptors score 0");
        assert!(similarity(&a, &random(4, D, &mut rng)).is_err());
    }

    #[test]
    fn rotation_composes() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let f = random(V, 8, &mut rng);
        for a in 0..V {
            for b in 0..V {
                assert_eq!(f.rotate(a).rotate(b), f.rotate((a + b) % V));
            }
        }
        assert_eq!(f.rotate(V), f);
        assert_eq!(f.rotate(1).segment(0), f.segment(1));
    }
}
