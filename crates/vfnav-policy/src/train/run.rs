//! The training loop: the DART warm start, DAgger and PPO phases, the learning curve.

use std::path::Path;

use rand::Rng;
use tch::{nn, nn::OptimizerConfig};

use super::update::{BC_BUFFER, BC_EVAL_EPISODES, BC_EVAL_EVERY, BC_MINIBATCHES, BC_REPLAYS, aux_of};
use super::{EvalResult, LogPoint, Progress, Rollout, Trainer, UpdateStats, bc_update, ppo_lr, ppo_update};
use crate::error::Result;

impl Trainer {
    fn log(&mut self, phase: &str, ro: &Rollout, update: UpdateStats, eval: Option<EvalResult>) -> LogPoint {
        let k = self.window.len().max(1) as f64;
        let point = LogPoint {
            phase: phase.into(),
            env_steps: self.progress.bc_steps + self.progress.ppo_steps,
            train_success: self.window.iter().filter(|w| w.0).count() as f64 / k,
            train_spl: self.window.iter().map(|w| w.1).sum::<f64>() / k,
            reward: ro.rewards.iter().map(|&r| r as f64).sum::<f64>() / ro.rewards.len().max(1) as f64,
            update,
            // The figures only: the progress file does not keep the episodes, so neither does
            // the progress in memory (a resumed run's equals the one that saved it).
            eval: eval.map(|e| EvalResult { outcomes: Vec::new(), ..e }),
            seconds: self.timing,
            lr: if phase == "ppo" { self.lr } else { None },
        };
        self.window.clear();
        self.progress.log.push(point.clone());
        point
    }

    /// Runs (or resumes) training to the configured step counts, checkpointing into `ckpt` every
    /// `ckpt_every` updates; `on_point` sees every learning-curve point.
    pub fn run(
        &mut self,
        ckpt: &Path,
        ckpt_every: usize,
        on_point: &mut dyn FnMut(&LogPoint, &Progress),
    ) -> Result<()> {
        let per = (self.cfg.rollout * self.cfg.envs) as u64;
        let start = std::time::Instant::now();
        let base_seconds = self.progress.seconds;
        let mut since = 0;
        if self.cfg.aux.is_on() && self.progress.aux_since.is_none() {
            self.progress.aux_since = Some(self.progress.bc_steps + self.progress.ppo_steps);
        }
        let at = self.progress.bc_steps + self.progress.ppo_steps;
        // Runs without the field trained on free-point goals only.
        let share = self.progress.door_goals_since.map_or(0.0, |d| d.1);
        if share != self.cfg.door_goals {
            self.progress.door_goals_since = Some((at, self.cfg.door_goals));
        }
        match self.cfg.lr_final {
            Some(end) if self.progress.lr_decay_since.map(|d| d.1) != Some(end) => {
                self.progress.lr_decay_since = Some((self.progress.ppo_steps, end));
            }
            // Continued at the constant rate: the record goes (the curve keeps each update's rate).
            None if self.progress.ppo_steps < self.cfg.ppo_steps => self.progress.lr_decay_since = None,
            _ => {}
        }
        if self.cfg.dart_rollouts > 0 && !self.progress.dart_done {
            self.dart(
                ckpt,
                &mut |t: &mut Self| t.progress.seconds = base_seconds + start.elapsed().as_secs_f64(),
                on_point,
            )?;
            self.save_checkpoint(ckpt)?;
        }
        if self.progress.bc_steps < self.cfg.bc_steps {
            let mut opt = nn::Adam::default().build(&self.vs, self.cfg.bc_lr)?;
            let mut buffer: Vec<Rollout> = Vec::new();
            while self.progress.bc_steps < self.cfg.bc_steps {
                let frac = self.progress.bc_steps as f64 / self.cfg.bc_steps.max(1) as f64;
                // Expert only at first, then less and less: the last half is the policy's own.
                let beta = (self.cfg.dagger_beta0 * (1.0 - 2.0 * frac)).max(0.0);
                let t0 = std::time::Instant::now();
                let ro = self.collect(Some(beta))?;
                let t1 = std::time::Instant::now();
                // DAgger aggregates: train on the new rollout and on older ones from a buffer.
                let mut stats = bc_update(
                    &self.net,
                    &mut opt,
                    &ro,
                    1,
                    BC_MINIBATCHES,
                    aux_of(&self.aux_head, &self.cfg.aux),
                    &mut self.rng,
                    self.device,
                );
                for _ in 0..BC_REPLAYS.min(buffer.len()) {
                    let old = &buffer[self.rng.random_range(0..buffer.len())];
                    let s = bc_update(
                        &self.net,
                        &mut opt,
                        old,
                        1,
                        BC_MINIBATCHES,
                        aux_of(&self.aux_head, &self.cfg.aux),
                        &mut self.rng,
                        self.device,
                    );
                    stats.policy = 0.5 * (stats.policy + s.policy);
                }
                stats.loss = stats.policy;
                let ro_log = ro.shallow();
                if buffer.len() >= BC_BUFFER {
                    buffer.remove(0);
                }
                buffer.push(ro);
                let ro = ro_log;
                self.timing = [(t1 - t0).as_secs_f64(), t1.elapsed().as_secs_f64()];
                self.progress.bc_steps += per;
                let updates = self.progress.bc_steps / per;
                let eval = if self.cfg.eval_every > 0 && updates.is_multiple_of(BC_EVAL_EVERY) {
                    Some(self.evaluate(BC_EVAL_EPISODES.min(self.cfg.eval_episodes))?)
                } else {
                    None
                };
                self.progress.seconds = base_seconds + start.elapsed().as_secs_f64();
                let p = self.log("bc", &ro, stats, eval);
                on_point(&p, &self.progress);
                since += 1;
                if since >= ckpt_every {
                    self.save_checkpoint(ckpt)?;
                    since = 0;
                }
            }
            self.save_checkpoint(ckpt)?;
        }
        let mut opt = nn::Adam::default().build(&self.vs, self.cfg.ppo.lr)?;
        while self.progress.ppo_steps < self.cfg.ppo_steps {
            let lr = ppo_lr(
                self.cfg.ppo.lr,
                self.progress.lr_decay_since,
                self.progress.ppo_steps,
                self.cfg.ppo_steps,
            );
            opt.set_lr(lr);
            self.lr = Some(lr);
            let t0 = std::time::Instant::now();
            let ro = self.collect(None)?;
            let t1 = std::time::Instant::now();
            let warm = self.progress.ppo_updates < self.cfg.value_warmup_updates && self.cfg.bc_steps > 0;
            let ppo = self.cfg.ppo.clone();
            let aux = aux_of(&self.aux_head, &self.cfg.aux);
            let stats = ppo_update(&self.net, &mut opt, &ro, &ppo, warm, aux, &mut self.rng, self.device);
            self.timing = [(t1 - t0).as_secs_f64(), t1.elapsed().as_secs_f64()];
            self.progress.ppo_steps += per;
            self.progress.ppo_updates += 1;
            let eval =
                if self.cfg.eval_every > 0 && self.progress.ppo_updates.is_multiple_of(self.cfg.eval_every) {
                    Some(self.evaluate(self.cfg.eval_episodes)?)
                } else {
                    None
                };
            self.progress.seconds = base_seconds + start.elapsed().as_secs_f64();
            let p = self.log("ppo", &ro, stats, eval);
            on_point(&p, &self.progress);
            since += 1;
            if since >= ckpt_every {
                self.save_checkpoint(ckpt)?;
                since = 0;
            }
        }
        self.save_checkpoint(ckpt)
    }

    /// DART warm start: collect `dart_rollouts` rollouts with the noisy expert driving, then
    /// `dart_epochs` passes of behaviour cloning over all of them, checkpointing after each.
    fn dart(
        &mut self,
        ckpt: &Path,
        clock: &mut dyn FnMut(&mut Self),
        on_point: &mut dyn FnMut(&LogPoint, &Progress),
    ) -> Result<()> {
        let per = (self.cfg.rollout * self.cfg.envs) as u64;
        let mut data = Vec::with_capacity(self.cfg.dart_rollouts);
        let t0 = std::time::Instant::now();
        for _ in 0..self.cfg.dart_rollouts {
            data.push(self.collect_with(Some(1.0), self.cfg.dart_noise)?);
        }
        let collect_s = t0.elapsed().as_secs_f64();
        self.window.clear();
        let mut opt = nn::Adam::default().build(&self.vs, self.cfg.bc_lr)?;
        for epoch in self.progress.dart_epochs_done..self.cfg.dart_epochs {
            let t1 = std::time::Instant::now();
            let mut order: Vec<usize> = (0..data.len()).collect();
            for i in (1..order.len()).rev() {
                let j = self.rng.random_range(0..=i);
                order.swap(i, j);
            }
            let mut stats = UpdateStats::default();
            for &k in &order {
                let s = bc_update(
                    &self.net,
                    &mut opt,
                    &data[k],
                    1,
                    BC_MINIBATCHES,
                    aux_of(&self.aux_head, &self.cfg.aux),
                    &mut self.rng,
                    self.device,
                );
                stats.policy += s.policy / order.len() as f64;
                stats.entropy += s.entropy / order.len() as f64;
            }
            stats.loss = stats.policy;
            self.timing = [collect_s, t1.elapsed().as_secs_f64()];
            let eval = if self.cfg.eval_every > 0 {
                Some(self.evaluate(BC_EVAL_EPISODES.min(self.cfg.eval_episodes))?)
            } else {
                None
            };
            // On the curve, pass k of n sits at k/n of the DART data.
            let p = LogPoint {
                phase: format!("dart-epoch-{epoch}"),
                env_steps: per * data.len() as u64 * (epoch as u64 + 1) / self.cfg.dart_epochs.max(1) as u64,
                update: stats,
                eval,
                seconds: self.timing,
                ..LogPoint::default()
            };
            self.progress.log.push(p.clone());
            self.progress.dart_epochs_done = epoch + 1;
            clock(self);
            on_point(&p, &self.progress);
            self.save_checkpoint(ckpt)?;
        }
        self.progress.dart_done = true;
        Ok(())
    }
}
