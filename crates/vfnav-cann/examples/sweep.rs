//! Sweeps the distance unit of Eq. 13 (`q_unit_m`) and the head-direction input gain on synthetic
//! score maps: a 16 × 16 m grid, the true view and an equal twin 5.8 m away, noisy odometry (Eq. 7
//! noise), 300 steps. Prints mean position / heading error per setting.
//!
//! `cargo run --release -p vfnav-cann --example sweep`
#![allow(clippy::print_stdout)]

use std::f64::consts::{PI, TAU};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use vfnav_cann::{
    Grid, GridCellParams, HeadDirectionParams, Localizer, LocalizerParams, Mode, Odometry, Pose, Scores,
};

const V: usize = 16;

fn angle_diff(a: f64, b: f64) -> f64 {
    (a - b + PI).rem_euclid(TAU) - PI
}

fn main() -> Result<(), vfnav_cann::CannError> {
    let g = Grid { x0: 0.0, y0: 0.0, res_m: 0.1, nx: 160, ny: 160 };
    // Trajectory and odometry.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let noise = (Normal::new(0.0, 0.02).ok(), Normal::new(0.0, 2f64.to_radians()).ok());
    let (Some(nd), Some(na)) = noise else { return Ok(()) };
    let mut p = Pose { x: 4.0, y: 4.0, yaw: 0.0 };
    let mut truth = vec![p];
    let mut odo = Vec::new();
    for t in 0..300 {
        let turn = if t % 5 == 4 { 12f64.to_radians() } else { 0.0 };
        let d = if t % 5 == 4 { 0.0 } else { 0.25 };
        let (d, turn) = if !(2.0..8.0).contains(&(p.x + d * p.yaw.cos()))
            || !(2.0..8.0).contains(&(p.y + d * p.yaw.sin()))
        {
            (0.0, 40f64.to_radians())
        } else {
            (d, turn)
        };
        p = Pose { x: p.x + d * p.yaw.cos(), y: p.y + d * p.yaw.sin(), yaw: (p.yaw + turn).rem_euclid(TAU) };
        truth.push(p);
        odo.push(Odometry {
            d_m: if d > 0.0 { d + nd.sample(&mut rng) } else { 0.0 },
            theta_rad: turn + na.sample(&mut rng),
            alpha_rad: if d > 0.0 { na.sample(&mut rng) } else { 0.0 },
        });
    }
    let mut scores = Vec::new();
    for t in 0..odo.len() {
        let p = truth[t + 1];
        let twin = (p.x + 4.1, p.y + 4.1);
        let mut v = vec![0.0f32; g.len() * V];
        for j in 0..g.ny {
            for i in 0..g.nx {
                let (x, y) = g.to_point(i as f64, j as f64);
                for k in 0..V {
                    let a = angle_diff(TAU * k as f64 / V as f64, p.yaw);
                    let head = 0.5 + 0.5 * a.cos();
                    let peak = |cx: f64, cy: f64| (-((x - cx).powi(2) + (y - cy).powi(2)) / 0.18).exp();
                    let s = 0.4 + 0.5 * (peak(p.x, p.y).max(peak(twin.0, twin.1)) * head) as f32;
                    v[(j * g.nx + i) * V + k] = s + rng.random::<f32>() * 0.15;
                }
            }
        }
        scores.push(v);
    }
    let run = |params: LocalizerParams| -> Result<(f64, f64), vfnav_cann::CannError> {
        let mut loc = Localizer::new(g, params, None)?;
        loc.init_known(truth[0])?;
        let (mut ep, mut eh) = (0.0, 0.0);
        for t in 0..odo.len() {
            let e = loc.step(odo[t], Some(Scores { nx: g.nx, ny: g.ny, v: V, values: &scores[t] }))?;
            ep += (e.x - truth[t + 1].x).hypot(e.y - truth[t + 1].y);
            eh += angle_diff(e.yaw, truth[t + 1].yaw).abs();
        }
        Ok((ep / odo.len() as f64, (eh / odo.len() as f64).to_degrees()))
    };
    let (o, oh) = run(LocalizerParams { mode: Mode::Odometry, ..LocalizerParams::default() })?;
    println!("odometry: {o:.3} m, {oh:.2}°");
    let (m, mh) = run(LocalizerParams { mode: Mode::Matching, ..LocalizerParams::default() })?;
    println!("matching: {m:.3} m, {mh:.2}°");
    println!("q_unit_m  hd_gain  t_error_m  r_error_deg");
    for unit in [0.1f32, 1.0, 5.0, 10.0, 16.0, 20.0, 25.0, 30.0, 40.0] {
        for gain in [0.05f32, 0.2, 1.0] {
            let params = LocalizerParams {
                grid: GridCellParams { q_unit_m: unit, ..GridCellParams::default() },
                hd: HeadDirectionParams { input_gain: gain, ..HeadDirectionParams::default() },
                ..LocalizerParams::default()
            };
            let (e, h) = run(params)?;
            println!("{unit:8.1}  {gain:7.2}  {e:9.3}  {h:11.2}");
        }
    }
    Ok(())
}
