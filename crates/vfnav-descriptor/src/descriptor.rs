//! Circular descriptors (Eq. 1), similarity (Eq. 2), rotation (Eq. 3), and score maps (Eq. 5, 6)
//! as one matrix product per query, with the grid and head-direction reductions (Eq. 12, 17).
//!
//! Conventions: segment k of an image descriptor covers bearings [2πk/V, 2π(k+1)/V) counter-
//! clockwise from the robot's heading; segment k of a map descriptor covers world bearings
//! [2πk/V, 2π(k+1)/V) from +x. A robot with yaw 2πs/V sees in its segment k what the map holds in
//! segment k + s, so `R(F_map, 2πs/V)` (Eq. 3) matches the image and the score map peaks at
//! rotation index k = s.

use faer::{Accum, MatMut, MatRef, Par};
use serde::{Deserialize, Serialize};
use vfnav_floorplan::{Building, GridSpec};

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
#[derive(Clone, Debug, PartialEq)]
pub struct ScoreMap {
    /// The grid (0.1 m).
    pub spec: GridSpec,
    /// Rotations.
    pub v: usize,
    /// `nx · ny · v` values, row-major by cell then rotation.
    pub values: Vec<f32>,
}

impl ScoreMap {
    /// An all-zero map.
    pub fn zeros(spec: GridSpec, v: usize) -> Self {
        Self { spec, v, values: vec![0.0; spec.len() * v] }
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

/// The map descriptors of a building's sample points (its interior cells on the 0.1 m grid),
/// each segment normalized to unit length, in row-major cell order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapDescriptors {
    /// Grid x0, y0, res, nx, ny.
    pub grid: (f64, f64, f64, usize, usize),
    /// Segments.
    pub v: usize,
    /// Floats per segment.
    pub d: usize,
    /// Cell index of every sample point, increasing.
    pub cells: Vec<u32>,
    /// `cells.len() × v × d` floats.
    pub data: Vec<f32>,
}

/// Points scored per matrix product (keeps the scratch in cache).
const BLOCK: usize = 512;

impl MapDescriptors {
    /// Builds from per-point descriptors (`descs[p]`, any scale) of `cells`.
    pub fn new(spec: &GridSpec, v: usize, d: usize, cells: Vec<u32>, mut data: Vec<f32>) -> Result<Self> {
        if data.len() != cells.len() * v * d {
            return Err(DescriptorError::Shape {
                what: "map descriptors",
                expected: format!("{} points x {v} x {d}", cells.len()),
                got: data.len(),
            });
        }
        if cells.windows(2).any(|w| w[0] >= w[1]) || cells.last().is_some_and(|&c| c as usize >= spec.len()) {
            return Err(DescriptorError::Shape {
                what: "map sample cells (sorted, inside the grid)",
                expected: format!("< {}", spec.len()),
                got: cells.len(),
            });
        }
        if data.iter().any(|x| !x.is_finite()) {
            return Err(DescriptorError::NonFinite { what: "map descriptors" });
        }
        normalize_segments(&mut data, d);
        Ok(Self { grid: (spec.x0, spec.y0, spec.res, spec.nx, spec.ny), v, d, cells, data })
    }

    /// The grid.
    pub fn spec(&self) -> GridSpec {
        let (x0, y0, res, nx, ny) = self.grid;
        GridSpec { x0, y0, res, nx, ny }
    }

    /// Number of sample points.
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// The descriptor of point `p` (normalized).
    pub fn point(&self, p: usize) -> Descriptor {
        let n = self.v * self.d;
        Descriptor { v: self.v, d: self.d, data: self.data[p * n..(p + 1) * n].to_vec() }
    }

    fn check_image(&self, image: &Descriptor) -> Result<Descriptor> {
        if image.v != self.v || image.d != self.d {
            return Err(DescriptorError::Shape {
                what: "image descriptor",
                expected: format!("{} x {}", self.v, self.d),
                got: image.data.len(),
            });
        }
        if image.data.iter().any(|x| !x.is_finite()) {
            return Err(DescriptorError::NonFinite { what: "image descriptor" });
        }
        Ok(image.normalized())
    }

    /// Scores points `p0..p1` into `out` (Eq. 6), by one matrix product per block:
    /// G = M_p · F̂_Iᵀ, then `S[p, s] = Σ_k G[p·V + (k + s) mod V, k] / 2V + 0.5`.
    fn score_points(
        &self,
        img: &Descriptor,
        p0: usize,
        p1: usize,
        scratch: &mut Vec<f32>,
        out: &mut ScoreMap,
    ) {
        let (v, d) = (self.v, self.d);
        let rhs = MatRef::from_row_major_slice(&img.data, v, d).transpose();
        let inv = 1.0 / (2.0 * v as f32);
        let mut p = p0;
        while p < p1 {
            let q = (p + BLOCK).min(p1);
            let rows = (q - p) * v;
            scratch.resize(rows * v, 0.0);
            let lhs = MatRef::from_row_major_slice(&self.data[p * v * d..q * v * d], rows, d);
            let dst = MatMut::from_row_major_slice_mut(&mut scratch[..rows * v], rows, v);
            faer::linalg::matmul::matmul(dst, Accum::Replace, lhs, rhs, 1.0f32, Par::Seq);
            for (b, point) in (p..q).enumerate() {
                let g = &scratch[b * v * v..(b + 1) * v * v];
                let cell = self.cells[point] as usize;
                let o = &mut out.values[cell * v..(cell + 1) * v];
                for s in 0..v {
                    let mut acc = 0.0f32;
                    for k in 0..v {
                        acc += g[((k + s) % v) * v + k];
                    }
                    o[s] = acc * inv + 0.5;
                }
            }
            p = q;
        }
    }

    /// The full score map of an image descriptor (Eq. 5, 6).
    pub fn score_map(&self, image: &Descriptor) -> Result<ScoreMap> {
        let img = self.check_image(image)?;
        let mut out = ScoreMap::zeros(self.spec(), self.v);
        let mut scratch = Vec::new();
        self.score_points(&img, 0, self.len(), &mut scratch, &mut out);
        Ok(out)
    }

    /// The score map restricted to the cells (i, j) with i in `i0..i1`, j in `j0..j1` (others
    /// are set to 0): the cost follows the window, not the plan. Equal, inside the window, to
    /// [`MapDescriptors::score_map`].
    pub fn score_window(
        &self,
        image: &Descriptor,
        i0: usize,
        i1: usize,
        j0: usize,
        j1: usize,
        out: &mut ScoreMap,
    ) -> Result<()> {
        let img = self.check_image(image)?;
        let spec = self.spec();
        if out.spec != spec || out.v != self.v {
            *out = ScoreMap::zeros(spec, self.v);
        } else {
            out.values.iter_mut().for_each(|x| *x = 0.0);
        }
        let mut scratch = Vec::new();
        let (i1, j1) = (i1.min(spec.nx), j1.min(spec.ny));
        for j in j0..j1 {
            let lo = spec.index(i0.min(spec.nx), j) as u32;
            let hi = spec.index(0, j) as u32 + i1 as u32;
            let p0 = self.cells.partition_point(|&c| c < lo);
            let p1 = self.cells.partition_point(|&c| c < hi);
            if p1 > p0 {
                self.score_points(&img, p0, p1, &mut scratch, out);
            }
        }
        Ok(())
    }

    /// The score map by direct loops over Eq. 2 and Eq. 3 (reference for tests).
    pub fn score_map_naive(&self, image: &Descriptor) -> Result<ScoreMap> {
        self.check_image(image)?;
        let mut out = ScoreMap::zeros(self.spec(), self.v);
        for p in 0..self.len() {
            let m = self.point(p);
            let cell = self.cells[p] as usize;
            for k in 0..self.v {
                out.values[cell * self.v + k] = similarity(image, &m.rotate(k))?;
            }
        }
        Ok(out)
    }
}

/// The sample points of a building: the cells the robot can stand in, its interior floor and the
/// open doorways between rooms (row-major, increasing). Doorways count: a robot passing a door
/// stands in them, and a score map with a hole there would push a localizer back into the room.
pub fn sample_cells(building: &Building) -> Vec<u32> {
    building.passable().iter().enumerate().filter(|(_, b)| **b).map(|(k, _)| k as u32).collect()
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

    #[test]
    fn gemm_score_map_equals_naive_loops() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let spec = GridSpec { x0: 0.0, y0: 0.0, res: 0.1, nx: 37, ny: 29 };
        let cells: Vec<u32> = (0..spec.len() as u32).filter(|c| c % 3 != 0).collect();
        let data: Vec<f32> = (0..cells.len() * V * D).map(|_| rng.random_range(-1.0..1.0)).collect();
        let map = MapDescriptors::new(&spec, V, D, cells, data).unwrap();
        let img = random(V, D, &mut rng);
        let fast = map.score_map(&img).unwrap();
        let slow = map.score_map_naive(&img).unwrap();
        let worst = fast.values.iter().zip(&slow.values).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
        assert!(worst < 1e-5, "max difference {worst}");
        // A window equals the full map inside it and is zero outside.
        let mut win = ScoreMap::zeros(spec, V);
        map.score_window(&img, 5, 20, 3, 11, &mut win).unwrap();
        for j in 0..spec.ny {
            for i in 0..spec.nx {
                let c = spec.index(i, j);
                let inside = (5..20).contains(&i) && (3..11).contains(&j);
                for k in 0..V {
                    let want = if inside { fast.values[c * V + k] } else { 0.0 };
                    assert_eq!(win.values[c * V + k], want);
                }
            }
        }
    }

    #[test]
    fn score_map_peaks_at_the_true_rotation_and_reductions() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let spec = GridSpec { x0: 0.0, y0: 0.0, res: 0.1, nx: 10, ny: 10 };
        let cells: Vec<u32> = (0..100).collect();
        let data: Vec<f32> = (0..100 * V * 16).map(|_| rng.random_range(-1.0..1.0)).collect();
        let map = MapDescriptors::new(&spec, V, 16, cells, data).unwrap();
        // The image seen at cell 42 with yaw index 5 is R(F_m(42), 5).
        let img = map.point(42).rotate(5);
        let s = map.score_map(&img).unwrap();
        let best = (0..s.values.len()).max_by(|&a, &b| s.values[a].total_cmp(&s.values[b])).unwrap();
        assert_eq!((best / V, best % V), (42, 5));
        let g = s.grid_scores();
        assert!((g[42] - 1.0).abs() < 1e-5);
        let h = s.heading_scores(2.0, 4.0, 1.5);
        assert_eq!((0..V).max_by(|&a, &b| h[a].total_cmp(&h[b])).unwrap(), 5);
        // Bad input: wrong shape, NaN.
        assert!(map.score_map(&Descriptor::new(V, 8, vec![0.0; V * 8]).unwrap()).is_err());
        assert!(Descriptor::new(V, 16, vec![f32::NAN; V * 16]).is_err());
    }
}
