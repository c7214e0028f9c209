//! The head-direction network: a circular 1D continuous attractor network (§4.2.3). Cell c stands
//! for heading `2πc/n`; shift by the turn (1D Eq. 8–11 with wrap-around), activation from the
//! heading scores of Eq. 17 interpolated onto the ring, and the dynamics of Eq. 15–16 in 1D.

use std::f64::consts::TAU;

use serde::{Deserialize, Serialize};

use crate::error::{Result, param};
use crate::kernel::{Kernel, convolve_ring};

/// Parameters of the head-direction ring.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeadDirectionParams {
    /// Cells on the ring (heading resolution `360° / cells`).
    pub cells: usize,
    /// Excitation σ, cells (as the grid cells: 1.5).
    pub excitation_sigma_cells: f32,
    /// Inhibition σ, cells (2).
    pub inhibition_sigma_cells: f32,
    /// Total weight of the inhibition kernel (the excitation's is 1).
    pub inhibition_gain: f32,
    /// Global inhibition subtracted from every cell.
    pub global_inhibition: f32,
    /// The heading scores are added to the activity times this gain (paper: 1; 0.2 by the sweep in `docs/LOCALIZATION.md`).
    pub input_gain: f32,
    /// Subtract the smallest heading score before adding (only the contrast between headings is
    /// evidence; a uniform offset would flatten the ring). Paper: silent.
    pub subtract_min: bool,
    /// Kernel truncation, a fraction of the centre tap.
    pub kernel_cutoff: f32,
    /// Half-width (degrees) of the arc around the ring's peak that the heading scores may excite
    /// once the localizer tracks (see [`HeadDirection::activate_near`]); 180 = the whole ring
    /// (the paper, which is silent). Where a place looks alike from opposite directions (a
    /// corridor) the whole ring lets a second bump grow at the wrong heading while the robot turns
    /// in place, until it wins and the estimate walks backwards (docs/LOCALIZATION.md).
    #[serde(default = "default_input_window_deg")]
    pub input_window_deg: f32,
    /// The heading scores onto the ring by trigonometric (band-limited) interpolation of the
    /// `v` rotations instead of linear: the correlation of two circular descriptors holds no
    /// frequency above `v / 2`, so the sum of its Fourier terms is its value between rotations.
    /// Beside a sharp peak it dips below the smallest score, where linear input never does
    /// (an option, off by default: docs/LOCALIZATION.md, "Heading input on office floors").
    #[serde(default)]
    pub smooth_input: bool,
}

fn default_input_window_deg() -> f32 {
    HeadDirectionParams::default().input_window_deg
}

impl Default for HeadDirectionParams {
    fn default() -> Self {
        Self {
            cells: 72,
            excitation_sigma_cells: 1.5,
            inhibition_sigma_cells: 2.0,
            inhibition_gain: 0.5,
            global_inhibition: 0.015,
            input_gain: 0.2,
            subtract_min: true,
            kernel_cutoff: 1e-4,
            input_window_deg: 90.0,
            smooth_input: false,
        }
    }
}

impl HeadDirectionParams {
    pub(crate) fn check(&self) -> Result<()> {
        param("hd.cells", self.cells >= 8, || format!("{} (must be ≥ 8)", self.cells))?;
        let pos = |v: f32| v.is_finite() && v > 0.0;
        let nonneg = |v: f32| v.is_finite() && v >= 0.0;
        param("hd.excitation_sigma_cells", pos(self.excitation_sigma_cells), || "must be > 0".into())?;
        param("hd.inhibition_sigma_cells", pos(self.inhibition_sigma_cells), || "must be > 0".into())?;
        param("hd.inhibition_gain", nonneg(self.inhibition_gain), || "must be ≥ 0".into())?;
        param("hd.global_inhibition", nonneg(self.global_inhibition), || "must be ≥ 0".into())?;
        param("hd.input_gain", nonneg(self.input_gain), || "must be ≥ 0".into())?;
        param("hd.input_window_deg", self.input_window_deg > 0.0 && self.input_window_deg <= 180.0, || {
            format!("{} (must be in (0, 180])", self.input_window_deg)
        })?;
        param("hd.kernel_cutoff", self.kernel_cutoff > 0.0 && self.kernel_cutoff < 1.0, || {
            "must be in (0, 1)".into()
        })?;
        let k = Kernel::gaussian(self.inhibition_sigma_cells, 1.0, self.kernel_cutoff, 1);
        param("hd.cells", 2 * k.radius < self.cells, || {
            format!("{} cells cannot hold a kernel of radius {}", self.cells, k.radius)
        })
    }
}

/// The ring's state and scratch.
#[derive(Clone, Debug)]
pub struct HeadDirection {
    params: HeadDirectionParams,
    exc: Kernel,
    inh: Kernel,
    p: Vec<f32>,
    tmp: Vec<f32>,
    e: Vec<f32>,
    collapses: u64,
}

impl HeadDirection {
    /// A ring with zero activity until initialized.
    pub fn new(params: HeadDirectionParams) -> Result<Self> {
        params.check()?;
        let n = params.cells;
        Ok(Self {
            exc: Kernel::gaussian(params.excitation_sigma_cells, 1.0, params.kernel_cutoff, 1),
            inh: Kernel::gaussian(
                params.inhibition_sigma_cells,
                params.inhibition_gain,
                params.kernel_cutoff,
                1,
            ),
            params,
            p: vec![0.0; n],
            tmp: vec![0.0; n],
            e: vec![0.0; n],
            collapses: 0,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &HeadDirectionParams {
        &self.params
    }

    /// The activity (sums to 1).
    pub fn activity(&self) -> &[f32] {
        &self.p
    }

    /// Dynamics steps that silenced the ring and fell back.
    pub fn collapses(&self) -> u64 {
        self.collapses
    }

    fn cells_per_rad(&self) -> f64 {
        self.params.cells as f64 / TAU
    }

    /// A bump at `yaw`.
    pub fn set_bump(&mut self, yaw_rad: f64) {
        let n = self.params.cells;
        let c = yaw_rad.rem_euclid(TAU) * self.cells_per_rad();
        let s = f64::from(self.params.excitation_sigma_cells);
        for k in 0..n {
            let d = (k as f64 - c).rem_euclid(n as f64);
            let d = d.min(n as f64 - d);
            self.p[k] = (-d * d / (2.0 * s * s)).exp() as f32;
        }
        self.normalize_or_uniform();
    }

    /// Uniform activity (no prior).
    pub fn set_uniform(&mut self) {
        let n = self.params.cells;
        self.p.iter_mut().for_each(|v| *v = 1.0 / n as f32);
    }

    /// Shifts the activity by `theta_rad` (1D residual scheme, wrap-around).
    pub fn shift(&mut self, theta_rad: f64) {
        let n = self.params.cells;
        let d = theta_rad.rem_euclid(TAU) * self.cells_per_rad();
        let s = d.floor();
        let f = (d - s) as f32;
        let s = s as usize % n;
        for c in 0..n {
            let a = (c + 2 * n - s) % n;
            let b = (c + 2 * n - s - 1) % n;
            self.tmp[c] = (1.0 - f) * self.p[a] + f * self.p[b];
        }
        std::mem::swap(&mut self.p, &mut self.tmp);
    }

    /// Activation: adds the heading scores (`v` values, rotation k = heading `2πk/v`),
    /// interpolated linearly onto the ring, less their minimum if configured, times the gain.
    /// Scores must be finite (the caller checks).
    pub fn activate(&mut self, heading_scores: &[f32]) {
        self.activate_near(heading_scores, std::f64::consts::PI);
    }

    /// [`HeadDirection::activate`], but only the cells within `window_rad` of the ring's peak (as
    /// it is before the activation) take the input; the others keep their activity. With `π` or
    /// more, the whole ring.
    pub fn activate_near(&mut self, heading_scores: &[f32], window_rad: f64) {
        let v = heading_scores.len();
        if v == 0 {
            return;
        }
        let n = self.params.cells;
        let lo = if self.params.subtract_min {
            heading_scores.iter().copied().fold(f32::INFINITY, f32::min)
        } else {
            0.0
        };
        let peak = self.peak();
        let half = window_rad * self.cells_per_rad();
        let smooth = self.params.smooth_input.then(|| trig_interpolate(heading_scores, n));
        for c in 0..n {
            let d = (c as f64 - peak as f64).rem_euclid(n as f64);
            if d.min(n as f64 - d) > half + 1e-9 {
                continue;
            }
            let s = match &smooth {
                Some(t) => t[c],
                None => {
                    let u = c as f64 * v as f64 / n as f64;
                    let k0 = u.floor() as usize % v;
                    let w = (u - u.floor()) as f32;
                    (1.0 - w) * heading_scores[k0] + w * heading_scores[(k0 + 1) % v]
                }
            };
            let x = self.p[c] + self.params.input_gain * (s - lo);
            self.p[c] = x.max(0.0);
        }
    }

    /// Excitation minus inhibition (circular), minus the global inhibition, clamp, normalize;
    /// on collapse the activity before the dynamics is kept.
    pub fn dynamics(&mut self) {
        let n = self.params.cells;
        convolve_ring(&self.p, &self.exc, &mut self.e);
        convolve_ring(&self.p, &self.inh, &mut self.tmp);
        let phi = self.params.global_inhibition;
        for c in 0..n {
            self.tmp[c] = (self.e[c] - self.tmp[c] - phi).max(0.0);
        }
        let sum: f64 = self.tmp.iter().map(|&v| f64::from(v)).sum();
        if sum > 0.0 && sum.is_finite() {
            std::mem::swap(&mut self.p, &mut self.tmp);
            let inv = (1.0 / sum) as f32;
            self.p.iter_mut().for_each(|v| *v *= inv);
        } else {
            self.collapses += 1;
            self.normalize_or_uniform();
        }
    }

    fn normalize_or_uniform(&mut self) {
        let sum: f64 = self.p.iter().map(|&v| f64::from(v)).sum();
        if sum > 0.0 && sum.is_finite() {
            let inv = (1.0 / sum) as f32;
            self.p.iter_mut().for_each(|v| *v *= inv);
        } else {
            self.set_uniform();
        }
    }

    /// The most active cell (the first of equals).
    fn peak(&self) -> usize {
        (0..self.p.len()).fold(0, |b, c| if self.p[c] > self.p[b] { c } else { b })
    }

    /// The decoded heading (radians in [0, 2π)): the peak refined by the circular mean of the
    /// cells within `radius` of it, and the share of the activity in that window.
    pub fn decode(&self, radius: usize) -> (f64, f64) {
        let n = self.params.cells;
        let peak = self.peak();
        let (mut sx, mut sy, mut s) = (0.0f64, 0.0f64, 0.0f64);
        let r = radius.min(n / 2 - 1) as isize;
        for o in -r..=r {
            let c = (peak as isize + o).rem_euclid(n as isize) as usize;
            let a = c as f64 / self.cells_per_rad();
            let v = f64::from(self.p[c]);
            sx += v * a.cos();
            sy += v * a.sin();
            s += v;
        }
        if s > 0.0 { (sy.atan2(sx).rem_euclid(TAU), s) } else { (peak as f64 / self.cells_per_rad(), 0.0) }
    }
}

/// The `v` samples `h` (sample k at angle `2πk/v`) at `n` equally spaced angles (cell c at
/// `2πc/n`) by trigonometric interpolation: the sum of their discrete Fourier terms, the
/// Nyquist term (even `v`) as a cosine. Exact at the samples' angles when `n` is a multiple of `v`.
pub(crate) fn trig_interpolate(h: &[f32], n: usize) -> Vec<f32> {
    let v = h.len();
    let tau = std::f64::consts::TAU;
    let mut re = vec![0.0f64; v / 2 + 1];
    let mut im = vec![0.0f64; v / 2 + 1];
    for w in 0..=v / 2 {
        for (k, &x) in h.iter().enumerate() {
            let a = tau * (w * k) as f64 / v as f64;
            re[w] += f64::from(x) * a.cos();
            im[w] -= f64::from(x) * a.sin();
        }
    }
    (0..n)
        .map(|c| {
            let t = tau * c as f64 / n as f64;
            let mut s = re[0];
            for w in 1..=v / 2 {
                let (c_, s_) = ((w as f64 * t).cos(), (w as f64 * t).sin());
                let term = re[w] * c_ - im[w] * s_;
                s += if 2 * w == v { term } else { 2.0 * term };
            }
            (s / v as f64) as f32
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bump_decodes_to_its_heading_and_shifts() {
        let mut h = HeadDirection::new(HeadDirectionParams::default()).unwrap();
        h.set_bump(1.0);
        assert!((h.decode(4).0 - 1.0).abs() < 0.01, "{}", h.decode(4).0);
        h.shift(-2.0);
        let want = (1.0f64 - 2.0).rem_euclid(TAU);
        assert!((h.decode(4).0 - want).abs() < 0.01, "{}", h.decode(4).0);
    }

    /// Scores that favour the heading opposite the bump, every step, while the robot turns in
    /// place (the corridor case): the whole ring grows a second bump there that takes over; the
    /// window keeps the estimate with the odometry.
    #[test]
    fn the_input_window_keeps_an_opposite_bump_from_taking_over() {
        let run = |window_deg: f64| {
            let mut h = HeadDirection::new(HeadDirectionParams::default()).unwrap();
            let mut yaw = 0.3f64;
            h.set_bump(yaw);
            for _ in 0..60 {
                let turn = 10f64.to_radians();
                yaw += turn;
                h.shift(turn);
                // V = 16 scores: highest around yaw + π, a weaker true peak at yaw.
                let s: Vec<f32> = (0..16)
                    .map(|k| {
                        let a = k as f64 * TAU / 16.0;
                        let near = |c: f64| (a - c).cos().max(0.0).powi(4);
                        (0.5 + 0.3 * near(yaw + std::f64::consts::PI) + 0.15 * near(yaw)) as f32
                    })
                    .collect();
                h.activate_near(&s, window_deg.to_radians());
                h.dynamics();
            }
            let (est, _) = h.decode(3);
            let e = (est - yaw).rem_euclid(TAU);
            e.min(TAU - e).to_degrees()
        };
        let whole = run(180.0);
        let windowed = run(90.0);
        assert!(whole > 150.0, "the whole ring should flip to the opposite heading: {whole}°");
        assert!(windowed < 10.0, "the window should hold the odometry's heading: {windowed}°");
    }

    #[test]
    fn activation_pulls_the_heading() {
        let mut h = HeadDirection::new(HeadDirectionParams::default()).unwrap();
        h.set_uniform();
        let mut s = vec![0.5f32; 16];
        s[4] = 0.9; // heading π/2
        h.activate(&s);
        h.dynamics();
        assert!((h.decode(4).0 - std::f64::consts::FRAC_PI_2).abs() < 0.05, "{}", h.decode(4).0);
    }

    /// Trigonometric interpolation returns the samples at their own angles and any band-limited
    /// curve (frequencies below `v / 2`) exactly between them.
    #[test]
    fn trigonometric_interpolation_is_exact_for_band_limited_scores() {
        let f = |t: f64| 0.5 + 0.2 * (t - 0.3).cos() + 0.1 * (3.0 * t + 1.0).cos() + 0.05 * (7.0 * t).sin();
        let v = 16;
        let h: Vec<f32> = (0..v).map(|k| f(TAU * k as f64 / v as f64) as f32).collect();
        let at_samples = trig_interpolate(&h, 64);
        for k in 0..v {
            assert!((at_samples[4 * k] - h[k]).abs() < 1e-5, "sample {k}");
        }
        for (c, &x) in trig_interpolate(&h, 72).iter().enumerate() {
            let want = f(TAU * c as f64 / 72.0) as f32;
            assert!((x - want).abs() < 1e-5, "cell {c}: {x} against {want}");
        }
    }

    /// Heading scores of 16 rotations peaked at `peak` (radians), 0.5 far from it and 0.8 at it,
    /// the sharper the larger `kappa` (a von Mises shape).
    fn peaked_scores(peak: f64, kappa: f64) -> Vec<f32> {
        (0..16)
            .map(|k| (0.5 + 0.3 * (kappa * ((TAU * k as f64 / 16.0 - peak).cos() - 1.0)).exp()) as f32)
            .collect()
    }

    /// Both interpolations pass through the scores at the rotations; between them the linear
    /// one never falls below the smallest score, so activation never lowers a cell, while the
    /// trigonometric one dips below it beside a sharp peak and there lowers the activity.
    #[test]
    fn smooth_input_can_lower_cells_beside_a_sharp_peak_and_linear_input_cannot() {
        let peak = TAU * 4.4 / 16.0;
        let s = peaked_scores(peak, 20.0);
        let lowered = |smooth_input: bool| {
            let params = HeadDirectionParams { smooth_input, ..Default::default() };
            let mut h = HeadDirection::new(params).unwrap();
            h.set_bump(peak);
            let before = h.activity().to_vec();
            h.activate(&s);
            h.activity().iter().zip(&before).filter(|(a, b)| a < b).count()
        };
        assert_eq!(lowered(false), 0);
        assert!(lowered(true) > 0);
    }

    /// A single peak between two rotations, held for many steps: the ring settles at the same
    /// heading with either input, within a degree of the peak (the bump decodes the input's
    /// centre, not its maximum), so the two differ only while the robot moves.
    #[test]
    fn a_static_peak_between_rotations_settles_alike_with_either_input() {
        let peak = TAU * 4.4 / 16.0; // 99°, between the rotations at 90° and 112.5°
        let s = peaked_scores(peak, 6.0);
        let settle = |smooth_input: bool| {
            let params = HeadDirectionParams { smooth_input, ..Default::default() };
            let mut h = HeadDirection::new(params).unwrap();
            h.set_bump(peak + 0.3);
            for _ in 0..200 {
                h.activate(&s);
                h.dynamics();
            }
            h.decode(4).0
        };
        let (linear, smooth) = (settle(false), settle(true));
        for x in [linear, smooth] {
            assert!(
                (x - peak).abs() < 1f64.to_radians(),
                "{:.2}° against {:.2}°",
                x.to_degrees(),
                peak.to_degrees()
            );
        }
    }
}
