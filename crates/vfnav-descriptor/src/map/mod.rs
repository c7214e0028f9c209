//! Map descriptors as the DFT of their segment axis (Eq. 5, 6): the score map of a panorama over
//! every cell and heading, the window around a track, and the best cells of a global search.

use half::bf16;
use half::slice::HalfFloatSliceExt;
use serde::{Deserialize, Serialize};
use vfnav_floorplan::{Building, GridSpec};

use crate::descriptor::{Descriptor, ScoreMap, normalize_segments, similarity};
use crate::error::{DescriptorError, Result};
use crate::simd::{dot2, widen};

/// The map descriptors of a building's sample points (its interior cells on the 0.1 m grid),
/// each segment normalized to unit length, stored as their discrete Fourier transform along the
/// segment axis.
///
/// Why the spectrum: Eq. 6 for rotation s is `Σ_k ⟨m^{k+s}, f^k⟩`, a circular cross-correlation
/// over segments, so its DFT is `M̂[ω] · conj(F̂[ω])` per feature, frequency by frequency. A
/// query then costs V dot products of length D per point (one per real row of the spectrum,
/// against two query vectors) instead of the V² of the product M_p · F_Iᵀ: 8× fewer
/// multiply-adds at V = 16, for the same bytes.
///
/// Layout of `spectrum`: point-major, V rows of D per point: `spectrum[(p · V + r) · d + e]` for
/// point p, row kind r, feature e (a point's spectrum is one contiguous 4 KB run at V = 16,
/// D = 128, so a search that reads single points touches one page per point). Row 0 is Re M̂[0]; for even V row 1 is
/// Re M̂[V/2]; then rows (2ω, 2ω + 1) for odd V, (2ω, 2ω + 1) shifted by the Nyquist row for even
/// V, hold Re and Im of M̂[ω] for ω = 1 … ⌈V/2⌉ − 1 (see [`spectrum_rows`]).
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
    /// `v × cells.len() × d` bfloat16s: the normalized descriptors' spectra (layout above).
    /// Sixteen bits halve the bytes a full score map must read (it is bound by memory
    /// bandwidth), and bfloat16 widens to f32 by a shift, inside the dot product; scores move by
    /// less than 2e-3 (tested).
    pub spectrum: Vec<bf16>,
}

/// What each of the V real rows of a spectrum holds: `(ω, false)` for Re M̂[ω], `(ω, true)` for
/// Im M̂[ω]. Row 0 is (0, Re); for even V row 1 is (V/2, Re); the rest are Re, Im pairs for
/// ω = 1, 2, ….
pub fn spectrum_rows(v: usize) -> Vec<(usize, bool)> {
    let mut rows = vec![(0, false)];
    if v.is_multiple_of(2) && v >= 2 {
        rows.push((v / 2, false));
    }
    for w in 1..v.div_ceil(2) {
        rows.push((w, false));
        rows.push((w, true));
    }
    rows
}

/// The weight of segment i in the real row (ω, re/im) of a spectrum: cos(2πωi/V) for Re, and
/// −sin(2πωi/V) for Im (M̂[ω] = Σ_i m[i] e^{−2πiωi/V}).
fn basis(w: usize, im: bool, i: usize, v: usize) -> f64 {
    let a = std::f64::consts::TAU * (w * i) as f64 / v as f64;
    if im { -a.sin() } else { a.cos() }
}

/// The DFT of a `v × d` row-major descriptor along its segment axis, as the V real rows of
/// [`spectrum_rows`] (each `d` floats) into `out` (`v · d`).
fn forward_dft(seg: &[f32], v: usize, d: usize, out: &mut [f32]) {
    for (r, &(w, im)) in spectrum_rows(v).iter().enumerate() {
        let row = &mut out[r * d..(r + 1) * d];
        row.iter_mut().for_each(|x| *x = 0.0);
        for i in 0..v {
            let c = basis(w, im, i, v) as f32;
            for (o, &x) in row.iter_mut().zip(&seg[i * d..(i + 1) * d]) {
                *o += c * x;
            }
        }
    }
}

/// The image's side of a score-map query (see [`MapDescriptors::score_map`]).
struct Query {
    rows: Vec<(usize, bool)>,
    q: Vec<f32>,
    cos_t: Vec<f32>,
    sin_t: Vec<f32>,
    nw: usize,
}

/// Per point and frequency, the norms [`MapDescriptors::best_window`] bounds scores with (from
/// [`MapDescriptors::peak_index`]).
#[derive(Clone, Debug, PartialEq)]
pub struct PeakIndex {
    n: usize,
    nw: usize,
    norms: Vec<f32>,
    /// Tiles of `BLOCK_CELLS × BLOCK_CELLS` cells: their points' indices, one run per tile.
    members: Vec<u32>,
    /// Per tile, `members[start..end]`.
    ranges: Vec<(u32, u32)>,
    /// Per tile the mean of its points' spectra, as a map of one point per tile.
    centroids: Box<MapDescriptors>,
    /// Per tile and ω: max over its points of ‖M̂_p[ω] − centroid[ω]‖.
    radius: Vec<f32>,
    /// The rows of ω ≤ `BOUND_LEVELS[0]` of every point, in `members` order (the `low_rows` of
    /// D each): the cascade's first bound reads the points of a tile as one contiguous run
    /// instead of a few rows of each point's spectrum.
    low: Vec<bf16>,
    /// Which rows of each point's spectrum `low` holds, in order.
    low_rows: Vec<usize>,
    /// `norms` in `members` order.
    member_norms: Vec<f32>,
}

/// The side of [`PeakIndex`]'s tiles, cells (0.3 m at 0.1 m cells; measured against 4 with
/// `vfnav bench score`: docs/BENCHMARKS.md).
const BLOCK_CELLS: usize = 3;

/// The best cell of a score map, from [`MapDescriptors::best_window`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BestCell {
    /// Column.
    pub i: usize,
    /// Row.
    pub j: usize,
    /// Its best score over the rotations.
    pub score: f32,
    /// Points scored exactly to find it (of the map's `len()`).
    pub exact_points: usize,
    /// Whether it is certainly the full score map's best cell: always for
    /// [`MapDescriptors::best_window`]; for [`MapDescriptors::best_window_within`], unless its
    /// budget left out a point whose bound reached the score found.
    pub complete: bool,
}

/// [`MapDescriptors::best_window`]'s cascade: the frequencies ω ≤ each level's entry computed
/// exactly, the rest bounded (measured with `vfnav bench score`: docs/BENCHMARKS.md).
const BOUND_LEVELS: &[usize] = &[1, 3];

/// Points of the highest bounds scored exactly at each level of [`MapDescriptors::best_window`]'s
/// cascade, for the floor the other bounds must reach.
const FLOOR_POINTS: usize = 16;

/// Tiles of the highest bounds whose points are scored exactly first, for the floor the other
/// tiles' bounds must reach.
const FLOOR_TILES: usize = 2;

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
        let n = cells.len();
        let mut spectrum = vec![bf16::ZERO; n * v * d];
        let mut one = vec![0.0f32; v * d];
        for p in 0..n {
            forward_dft(&data[p * v * d..(p + 1) * v * d], v, d, &mut one);
            spectrum[p * v * d..(p + 1) * v * d].convert_from_f32_slice(&one);
        }
        Ok(Self { grid: (spec.x0, spec.y0, spec.res, spec.nx, spec.ny), v, d, cells, spectrum })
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

    /// The descriptor of point `p` (normalized), by the inverse DFT of its spectrum.
    pub fn point(&self, p: usize) -> Descriptor {
        let (v, d) = (self.v, self.d);
        let mut data = vec![0.0f32; v * d];
        for (r, &(w, im)) in spectrum_rows(v).iter().enumerate() {
            let row = self.row(p, r).to_f32_vec();
            // m[i] = (1/V) Σ_ω M̂[ω] e^{2πiωi/V}; the conjugate frequencies double the inner ones.
            let twice = if w == 0 || 2 * w == v { 1.0 } else { 2.0 };
            for i in 0..v {
                let c = (twice * basis(w, im, i, v) / v as f64) as f32;
                for (o, &x) in data[i * d..(i + 1) * d].iter_mut().zip(&row) {
                    *o += c * x;
                }
            }
        }
        Descriptor { v, d, data }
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

    /// The image's side of a query: per row r of the map spectrum, the d × 2 matrix
    /// [Re F̂[ω_r], Im F̂[ω_r]] (column-major), and the inverse-DFT weights.
    fn query(&self, img: &Descriptor) -> Query {
        let (v, d) = (self.v, self.d);
        let rows = spectrum_rows(v);
        let mut fhat = vec![0.0f32; v * d];
        forward_dft(&img.data, v, d, &mut fhat);
        let row_of = |w: usize, im: bool| rows.iter().position(|&x| x == (w, im));
        let mut q = vec![0.0f32; v * d * 2];
        for (r, &(w, _)) in rows.iter().enumerate() {
            let re = row_of(w, false).unwrap_or(0);
            q[r * 2 * d..r * 2 * d + d].copy_from_slice(&fhat[re * d..(re + 1) * d]);
            if let Some(imr) = row_of(w, true) {
                q[r * 2 * d + d..(r + 1) * 2 * d].copy_from_slice(&fhat[imr * d..(imr + 1) * d]);
            }
        }
        // c[s] = Σ_ω (Re Ĉ cos − Im Ĉ sin)(2πωs/V) · (1 or 2) / V.
        let nw = v / 2 + 1;
        let tau = std::f64::consts::TAU;
        let mut cos_t = vec![0.0f32; nw * v];
        let mut sin_t = vec![0.0f32; nw * v];
        for w in 0..nw {
            let twice = if w == 0 || 2 * w == v { 1.0 } else { 2.0 };
            for s in 0..v {
                let a = tau * (w * s) as f64 / v as f64;
                cos_t[w * v + s] = (twice * a.cos() / v as f64) as f32;
                sin_t[w * v + s] = (twice * a.sin() / v as f64) as f32;
            }
        }
        Query { rows, q, cos_t, sin_t, nw }
    }

    /// Scores points `p0..p1` into `out` (Eq. 6). Per row r of the map spectrum, the product
    /// of its block of points (points × D) with the image's [Re F̂[ω], Im F̂[ω]] (D × 2);
    /// then per point Ĉ[ω] = M̂[ω] · conj(F̂[ω]) and the inverse DFT gives
    /// `c[s] = Σ_k ⟨m^{k+s}, f^k⟩`, `S[p, s] = c[s] / 2V + 0.5`.
    fn score_points(&self, qy: &Query, p0: usize, p1: usize, scratch: &mut Vec<f32>, out: &mut ScoreMap) {
        let v = self.v;
        self.score_points_with(qy, p0, p1, scratch, |p, scores| {
            let cell = self.cells[p] as usize;
            out.values[cell * v..(cell + 1) * v].copy_from_slice(scores);
        });
    }

    /// [`MapDescriptors::score_points`], handing each point's V scores to `emit(point, scores)`.
    /// Point by point (each point's spectrum is contiguous), with no allocation once `scratch`
    /// has grown: a search that scores single points costs what a scan costs per point.
    fn score_points_with(
        &self,
        qy: &Query,
        p0: usize,
        p1: usize,
        scratch: &mut Vec<f32>,
        mut emit: impl FnMut(usize, &[f32]),
    ) {
        let (v, d) = (self.v, self.d);
        let Query { rows, q, cos_t, sin_t, nw } = qy;
        let nw = *nw;
        let inv = 1.0 / (2.0 * v as f32);
        // scratch: [g: 2V | Re Ĉ: nw | Im Ĉ: nw | scores: V].
        scratch.resize(2 * v + 2 * nw + v, 0.0);
        let (g, rest) = scratch.split_at_mut(2 * v);
        let (re_c, rest) = rest.split_at_mut(nw);
        let (im_c, o) = rest.split_at_mut(nw);
        for p in p0..p1 {
            // ⟨row r of the point, Re F̂⟩ and ⟨…, Im F̂⟩ of row r's ω. Each point's sums are
            // computed alone, in one order, so a window's scores are bit-equal to the full map's.
            for (r, g) in g.chunks_exact_mut(2).enumerate() {
                let (x, y) = q[r * 2 * d..(r + 1) * 2 * d].split_at(d);
                (g[0], g[1]) = dot2(self.row(p, r), x, y);
            }
            re_c.iter_mut().for_each(|x| *x = 0.0);
            im_c.iter_mut().for_each(|x| *x = 0.0);
            for (r, &(w, im)) in rows.iter().enumerate() {
                let (a, b) = (g[2 * r], g[2 * r + 1]);
                // Ĉ = (A + iB)(X − iY) = (AX + BY) + i(BX − AY).
                if im {
                    re_c[w] += b;
                    im_c[w] += a;
                } else {
                    re_c[w] += a;
                    im_c[w] -= b;
                }
            }
            for (s, o) in o.iter_mut().enumerate() {
                let mut c = 0.0f32;
                for w in 0..nw {
                    c += re_c[w] * cos_t[w * v + s] - im_c[w] * sin_t[w * v + s];
                }
                *o = c * inv + 0.5;
            }
            emit(p, o);
        }
    }

    /// Row r of point p's spectrum (D values).
    fn row(&self, p: usize, r: usize) -> &[bf16] {
        let at = (p * self.v + r) * self.d;
        &self.spectrum[at..at + self.d]
    }

    /// The point of cell `cell` (row-major index), if the cell is one of the map's.
    pub fn point_of_cell(&self, cell: u32) -> Option<usize> {
        self.cells.binary_search(&cell).ok()
    }

    /// The best score over the V headings (Eq. 6) of each of `points`, equal to the score map's
    /// values there; for a few points, without a score map of the plan's size.
    pub fn best_scores(&self, image: &Descriptor, points: &[usize]) -> Result<Vec<f32>> {
        let img = self.check_image(image)?;
        let qy = self.query(&img);
        let mut scratch = Vec::new();
        let mut out = Vec::with_capacity(points.len());
        for &p in points {
            if p >= self.len() {
                return Err(DescriptorError::Shape {
                    what: "map point",
                    expected: format!("< {}", self.len()),
                    got: p,
                });
            }
            self.score_points_with(&qy, p, p + 1, &mut scratch, |_, s| {
                out.push(s.iter().copied().fold(f32::NEG_INFINITY, f32::max));
            });
        }
        Ok(out)
    }

    /// The full score map of an image descriptor (Eq. 5, 6).
    pub fn score_map(&self, image: &Descriptor) -> Result<ScoreMap> {
        let img = self.check_image(image)?;
        let qy = self.query(&img);
        let mut out = ScoreMap::zeros(self.spec(), self.v);
        out.written = None;
        let mut scratch = Vec::new();
        self.score_points(&qy, 0, self.len(), &mut scratch, &mut out);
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
        let qy = self.query(&img);
        let spec = self.spec();
        if out.spec != spec || out.v != self.v {
            *out = ScoreMap::zeros(spec, self.v);
        } else {
            out.clear();
        }
        let mut scratch = Vec::new();
        let (i1, j1) = (i1.min(spec.nx), j1.min(spec.ny));
        let (i0, j0) = (i0.min(i1), j0.min(j1));
        out.written = Some([i0, i1, j0, j1]);
        for j in j0..j1 {
            let lo = spec.index(i0.min(spec.nx), j) as u32;
            let hi = spec.index(0, j) as u32 + i1 as u32;
            let p0 = self.cells.partition_point(|&c| c < lo);
            let p1 = self.cells.partition_point(|&c| c < hi);
            if p1 > p0 {
                self.score_points(&qy, p0, p1, &mut scratch, out);
            }
        }
        Ok(())
    }

    /// What [`MapDescriptors::best_window`] needs besides the spectra: per point and frequency ω
    /// the norm ‖M̂_p[ω]‖ over the D features (Re and Im), from the stored values. One pass over
    /// the map; build it once per map.
    pub fn peak_index(&self) -> PeakIndex {
        let (v, n) = (self.v, self.len());
        let nw = v / 2 + 1;
        let mut sq = vec![0.0f64; n * nw];
        for (r, &(w, _)) in spectrum_rows(v).iter().enumerate() {
            for p in 0..n {
                let row = self.row(p, r);
                sq[p * nw + w] += row.iter().map(|&b| f64::from(widen(b)).powi(2)).sum::<f64>();
            }
        }
        let norms: Vec<f32> = sq.into_iter().map(|x| x.sqrt() as f32).collect();
        let (members, ranges, centroids, radius) = self.tiles(nw);
        let low0 = BOUND_LEVELS[0].min(nw - 1);
        let low_rows: Vec<usize> =
            spectrum_rows(v).iter().enumerate().filter(|(_, (w, _))| *w <= low0).map(|(r, _)| r).collect();
        let mut low = Vec::with_capacity(n * low_rows.len() * self.d);
        let mut member_norms = Vec::with_capacity(n * nw);
        for &p in &members {
            for &r in &low_rows {
                low.extend_from_slice(self.row(p as usize, r));
            }
            member_norms.extend_from_slice(&norms[p as usize * nw..(p as usize + 1) * nw]);
        }
        PeakIndex {
            n,
            nw,
            norms,
            members,
            ranges,
            centroids: Box::new(centroids),
            radius,
            low,
            low_rows,
            member_norms,
        }
    }

    /// The tiles of [`PeakIndex`]: points grouped by `BLOCK_CELLS`-cell tiles of the grid, the
    /// mean spectrum of each (rounded to bfloat16 as stored, and the radius measured from that)
    /// and how far its points are from it per frequency.
    #[allow(clippy::type_complexity)]
    fn tiles(&self, nw: usize) -> (Vec<u32>, Vec<(u32, u32)>, MapDescriptors, Vec<f32>) {
        let (v, d, n) = (self.v, self.d, self.len());
        let spec = self.spec();
        let tiles_x = spec.nx.div_ceil(BLOCK_CELLS).max(1);
        let tile = |p: usize| {
            let c = self.cells[p] as usize;
            (c / spec.nx / BLOCK_CELLS) * tiles_x + (c % spec.nx) / BLOCK_CELLS
        };
        let mut members: Vec<u32> = (0..n as u32).collect();
        members.sort_by_key(|&p| (tile(p as usize), p));
        let mut ranges = Vec::new();
        let mut start = 0usize;
        while start < n {
            let t = tile(members[start] as usize);
            let mut end = start + 1;
            while end < n && tile(members[end] as usize) == t {
                end += 1;
            }
            ranges.push((start as u32, end as u32));
            start = end;
        }
        let nt = ranges.len();
        let rows = spectrum_rows(v);
        let mut spectrum = vec![bf16::ZERO; v * nt * d];
        let mut radius = vec![0.0f32; nt * nw];
        let mut mean = vec![0.0f64; d];
        for (t, &(a, b)) in ranges.iter().enumerate() {
            let pts = &members[a as usize..b as usize];
            let mut sq = vec![0.0f64; pts.len() * nw];
            for (r, &(w, _)) in rows.iter().enumerate() {
                mean.iter_mut().for_each(|x| *x = 0.0);
                for &p in pts {
                    let row = self.row(p as usize, r);
                    for (m, &x) in mean.iter_mut().zip(row) {
                        *m += f64::from(widen(x));
                    }
                }
                let c = &mut spectrum[(t * v + r) * d..(t * v + r + 1) * d];
                for (c, m) in c.iter_mut().zip(&mean) {
                    *c = bf16::from_f64(m / pts.len() as f64);
                }
                for (k, &p) in pts.iter().enumerate() {
                    let row = self.row(p as usize, r);
                    sq[k * nw + w] += row
                        .iter()
                        .zip(c.iter())
                        .map(|(&x, &y)| (f64::from(widen(x)) - f64::from(widen(y))).powi(2))
                        .sum::<f64>();
                }
            }
            for k in 0..pts.len() {
                for w in 0..nw {
                    let r = &mut radius[t * nw + w];
                    *r = r.max(sq[k * nw + w].sqrt() as f32);
                }
            }
        }
        let centroids = MapDescriptors { grid: self.grid, v, d, cells: (0..nt as u32).collect(), spectrum };
        (members, ranges, centroids, radius)
    }

    /// Ĉ_p[ω] = ⟨M̂_p[ω], conj F̂[ω]⟩ for ω ≤ `low` into `re[ω]`, `im[ω]` (zeroed first): the
    /// exact low-frequency terms [`MapDescriptors::best_window`]'s bounds start from.
    fn low_terms(&self, qy: &Query, p: usize, low: usize, re: &mut [f64], im: &mut [f64]) {
        re.iter_mut().for_each(|x| *x = 0.0);
        im.iter_mut().for_each(|x| *x = 0.0);
        for r in (0..qy.rows.len()).filter(|&r| qy.rows[r].0 <= low) {
            add_term(qy, r, self.row(p, r), re, im);
        }
    }

    /// The cell of the full score map's best score (the first such cell in row-major order, as a
    /// scan of [`MapDescriptors::score_map`] finds it), and `out` set to the score map within
    /// `radius` cells of it (the others 0), equal there to the full map. What matching needs
    /// (the best cell, and Eq. 17's headings around it) without scoring every point: a point's
    /// terms for the lowest frequencies, computed, plus Cauchy–Schwarz on the others,
    /// Σ_ω ‖M̂_p[ω]‖ ‖F̂[ω]‖, bound its score from above. First per tile of 3 × 3 cells: the
    /// exact score of the tile's mean spectrum plus Σ_ω ‖M̂_p[ω] − mean[ω]‖ ‖F̂[ω]‖ (the largest
    /// over its points) bounds all of them, so only the tiles whose bound reaches the best score
    /// of the two highest tiles' points go on. Then a cascade over their points
    /// (`BOUND_LEVELS`: ω ≤ 1, then ω ≤ 3 for those whose first bound reaches the best score
    /// found so far), then exact scores in order of the last bounds until the next one is below
    /// the best score. `None` for a map without points.
    pub fn best_window(
        &self,
        index: &PeakIndex,
        image: &Descriptor,
        radius: usize,
        out: &mut ScoreMap,
    ) -> Result<Option<BestCell>> {
        self.best_window_within(index, image, radius, out, usize::MAX)
    }

    /// [`MapDescriptors::best_window`] with a budget: at most `max_points` points get the finer
    /// bounds (those of the highest coarse bounds) and at most `max_points` are scored exactly
    /// after them (in order of their bounds), so a view the bounds cannot prune (a low best
    /// score: most points reach it) costs a bounded time. The cell found is then the best of
    /// the points read, exact where it was scored; [`BestCell::complete`] says whether a point
    /// left out could have been better.
    pub fn best_window_within(
        &self,
        index: &PeakIndex,
        image: &Descriptor,
        radius: usize,
        out: &mut ScoreMap,
        max_points: usize,
    ) -> Result<Option<BestCell>> {
        let (v, d, n) = (self.v, self.d, self.len());
        let nw = v / 2 + 1;
        if index.n != n || index.nw != nw {
            return Err(DescriptorError::Shape {
                what: "peak index (from another map?)",
                expected: format!("{n} points x {nw} frequencies"),
                got: index.norms.len(),
            });
        }
        let img = self.check_image(image)?;
        let qy = self.query(&img);
        if n == 0 {
            *out = ScoreMap::zeros(self.spec(), v);
            return Ok(None);
        }
        // ‖F̂[ω]‖ from the query's [Re F̂, Im F̂] pairs (each Re row holds its ω's pair).
        let mut nf = vec![0.0f64; nw];
        for (r, &(w, im)) in qy.rows.iter().enumerate() {
            if !im {
                nf[w] = qy.q[r * 2 * d..(r + 1) * 2 * d]
                    .iter()
                    .map(|&x| f64::from(x).powi(2))
                    .sum::<f64>()
                    .sqrt();
            }
        }
        // Upper bound on point p's best score: S = c / 2V + 0.5 with c[s] = Σ_ω (twice_ω / V)
        // Re(Ĉ[ω] e^{2πiωs/V}); the terms ω ≤ low are computed (max over s), each other at most
        // (twice_ω / V) |Ĉ[ω]| ≤ (twice_ω / V) ‖M̂_p[ω]‖ ‖F̂[ω]‖.
        let inv = 1.0 / (2.0 * v as f64);
        let mut re_c = vec![0.0f64; nw];
        let mut im_c = vec![0.0f64; nw];
        let mut bound = |p: usize, low: usize| -> f32 {
            self.low_terms(&qy, p, low, &mut re_c, &mut im_c);
            let mut top = f64::NEG_INFINITY;
            for s in 0..v {
                let c: f64 = (0..=low)
                    .map(|w| {
                        re_c[w] * f64::from(qy.cos_t[w * v + s]) - im_c[w] * f64::from(qy.sin_t[w * v + s])
                    })
                    .sum();
                top = top.max(c);
            }
            let rest: f64 = (low + 1..nw)
                .map(|w| f64::from(qy.cos_t[w * v]) * f64::from(index.norms[p * nw + w]) * nf[w])
                .sum();
            // The margin covers f32 rounding in the exact scores and the bound's own.
            ((top + rest) * inv + 0.5 + 1e-4 * (1.0 + (top.abs() + rest) * inv)) as f32
        };
        // The first level's bound, cheaper than `bound` and a little looser: the ω = 0 term is
        // the same for every rotation s, and a term 1 ≤ ω ≤ low is at most (twice_ω / V) |Ĉ[ω]|
        // for any s (the maximum over a continuous angle, ≥ the V rotations'): no loop over s.
        let low0 = BOUND_LEVELS[0].min(nw - 1);
        let weight: Vec<f64> = (0..nw).map(|w| f64::from(qy.cos_t[w * v])).collect();
        let rest_w: Vec<f64> = (0..nw).map(|w| if w > low0 { weight[w] * nf[w] } else { 0.0 }).collect();
        let mut re_l = vec![0.0f64; low0 + 1];
        let mut im_l = vec![0.0f64; low0 + 1];
        let mut coarse = |k: usize| -> f32 {
            // The exact terms ω ≤ low0 from the member-ordered copy (as `low_terms` would).
            re_l.iter_mut().for_each(|x| *x = 0.0);
            im_l.iter_mut().for_each(|x| *x = 0.0);
            for (j, &r) in index.low_rows.iter().enumerate() {
                let at = (k * index.low_rows.len() + j) * d;
                add_term(&qy, r, &index.low[at..at + d], &mut re_l, &mut im_l);
            }
            let mut top = weight[0] * re_l[0];
            for w in 1..=low0 {
                top += weight[w] * (re_l[w] * re_l[w] + im_l[w] * im_l[w]).sqrt();
            }
            let norms = &index.member_norms[k * nw..(k + 1) * nw];
            let rest: f64 = norms.iter().zip(&rest_w).map(|(&m, &k)| f64::from(m) * k).sum();
            // The margin as in `bound`.
            ((top + rest) * inv + 0.5 + 1e-4 * (1.0 + (top.abs() + rest) * inv)) as f32
        };
        let mut best: Option<(f32, usize)> = None;
        let mut scratch = Vec::new();
        let mut exact = 0usize;
        let mut score_exactly = |p: usize, best: &mut Option<(f32, usize)>| {
            exact += 1;
            self.score_points_with(&qy, p, p + 1, &mut scratch, |p, scores| {
                let top = scores.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                // Ties go to the lower point (= lower cell), as a row-major scan keeps the first.
                if best.is_none_or(|(b, q)| top > b || (top == b && p < q)) {
                    *best = Some((top, p));
                }
            });
        };
        // A cascade: coarse bounds for every point, finer ones for the points whose coarse bound
        // reaches the best score found so far (the exact score of the point with the highest
        // bound), then exact scores in order of the finest bounds until one falls short.
        // First, per tile: the centroid's exact best score plus, per frequency, how far any of
        // its points is from it (Cauchy–Schwarz on the difference) bound every point of the
        // tile. The points of the tiles with the highest bounds are scored exactly for a floor;
        // only the tiles whose bound reaches it go on, point by point.
        let mut tiles: Vec<(f32, u32)> = Vec::with_capacity(index.ranges.len());
        let mut tile_scratch = Vec::new();
        index.centroids.score_points_with(&qy, 0, index.ranges.len(), &mut tile_scratch, |t, scores| {
            let top = scores.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            let r = &index.radius[t * nw..(t + 1) * nw];
            let slack: f64 = (0..nw).map(|w| weight[w] * f64::from(r[w]) * nf[w]).sum::<f64>() * inv;
            let b = f64::from(top) + slack + 2e-4 * (1.0 + f64::from(top.abs()) + slack);
            tiles.push((b as f32, t as u32));
        });
        let k = FLOOR_TILES.min(tiles.len());
        if k > 0 {
            tiles.select_nth_unstable_by(k - 1, |a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
            for t in tiles.drain(..k) {
                let (a, b) = index.ranges[t.1 as usize];
                for &p in &index.members[a as usize..b as usize] {
                    score_exactly(p as usize, &mut best);
                }
            }
        }
        let tile_floor = best.map_or(f32::NEG_INFINITY, |(b, _)| b);
        let mut cand: Vec<(f32, u32)> = Vec::with_capacity(n);
        let mut left_out = f32::NEG_INFINITY;
        for (level, &low) in BOUND_LEVELS.iter().enumerate() {
            let low = low.min(nw - 1);
            if level == 0 {
                debug_assert_eq!(low, low0);
                for t in tiles.iter().filter(|t| t.0 >= tile_floor) {
                    let (a, b) = index.ranges[t.1 as usize];
                    cand.extend((a as usize..b as usize).map(|k| (coarse(k), index.members[k])));
                }
            } else if cand.is_empty() {
                break;
            } else {
                cand.iter_mut().for_each(|c| c.0 = bound(c.1 as usize, low));
            }
            // The few highest bounds scored exactly: a higher floor prunes more.
            let k = FLOOR_POINTS.min(cand.len());
            if k > 0 {
                cand.select_nth_unstable_by(k - 1, |a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
                for c in cand.drain(..k) {
                    score_exactly(c.1 as usize, &mut best);
                }
            }
            let floor = best.map_or(f32::NEG_INFINITY, |(b, _)| b);
            cand.retain(|c| c.0 >= floor);
            // Over budget: the highest bounds go on; the best bound left out is remembered.
            if cand.len() > max_points {
                cand.select_nth_unstable_by(max_points, |a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
                left_out = cand[max_points..].iter().fold(left_out, |m, c| m.max(c.0));
                cand.truncate(max_points);
            }
        }
        cand.sort_unstable_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        for (scored, (b, p)) in cand.into_iter().enumerate() {
            if best.is_some_and(|(s, _)| b < s) {
                break;
            }
            if scored >= max_points {
                left_out = left_out.max(b);
                break;
            }
            score_exactly(p as usize, &mut best);
        }
        let Some((score, p)) = best else { return Ok(None) };
        let complete = left_out < score;
        let spec = self.spec();
        let cell = self.cells[p] as usize;
        let (i, j) = (cell % spec.nx, cell / spec.nx);
        self.score_window(
            image,
            i.saturating_sub(radius),
            i + radius + 1,
            j.saturating_sub(radius),
            j + radius + 1,
            out,
        )?;
        Ok(Some(BestCell { i, j, score, exact_points: exact, complete }))
    }

    /// The score map by direct loops over Eq. 2 and Eq. 3 (reference for tests).
    pub fn score_map_naive(&self, image: &Descriptor) -> Result<ScoreMap> {
        self.check_image(image)?;
        let mut out = ScoreMap::zeros(self.spec(), self.v);
        out.written = None;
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

/// Adds row r's part of Ĉ[ω] = ⟨M̂[ω], conj F̂[ω]⟩ (`row` holds the map's row r) to `re[ω]`,
/// `im[ω]`: the exact low-frequency terms of [`MapDescriptors::best_window`]'s bounds.
fn add_term(qy: &Query, r: usize, row: &[bf16], re: &mut [f64], im: &mut [f64]) {
    let d = row.len();
    let (w, is_im) = qy.rows[r];
    let (x, y) = qy.q[r * 2 * d..(r + 1) * 2 * d].split_at(d);
    let (gx, gy) = dot2(row, x, y);
    let (gx, gy) = (f64::from(gx), f64::from(gy));
    // Ĉ = (A + iB)(X − iY) = (AX + BY) + i(BX − AY).
    if is_im {
        re[w] += gy;
        im[w] += gx;
    } else {
        re[w] += gx;
        im[w] -= gy;
    }
}

/// The sample points of a building: the cells the robot can stand in, its interior floor and the
/// open doorways between rooms (row-major, increasing). Doorways count: a robot passing a door
/// stands in them, and a score map with a hole there would push a localizer back into the room.
pub fn sample_cells(building: &Building) -> Vec<u32> {
    building.passable().iter().enumerate().filter(|(_, b)| **b).map(|(k, _)| k as u32).collect()
}

#[cfg(test)]
mod tests;
