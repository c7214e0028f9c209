//! The navigator's recovery from the two ways the learned policy gets stuck (docs/PLANNING.md):
//! pressing forward into something it does not steer round, and turning in place.
//!
//! The policy sees one forward image and the goal; a blocked forward step changes neither, so it
//! chooses forward again, for hundreds of steps. A robot knows it is blocked from its own wheel
//! odometry (a forward command that moved less than half a step), which is all this uses: no
//! simulator state. When it is blocked in most of the last steps, it turns a quarter turn away
//! (alternately left and right), drives two steps and hands back to the policy with its memory
//! cleared; after a full circle of turns in a row, it drives one step forward and clears it.

use std::collections::VecDeque;
use vfnav_core::Action;

/// When the watchdog steps in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnstickParams {
    /// Whether the watchdog runs at all (off: the paper's navigator).
    pub enabled: bool,
    /// Blocked forward steps among the last `window` steps that start the escape.
    pub blocked: usize,
    /// The window, steps.
    pub window: usize,
    /// Turns of the escape (10° each).
    pub escape_turns: usize,
    /// Forward steps of the escape after the turns.
    pub escape_forward: usize,
    /// Turns in place in a row after which the robot drives forward once.
    pub spin_turns: u32,
}

impl Default for UnstickParams {
    fn default() -> Self {
        Self { enabled: true, blocked: 6, window: 10, escape_turns: 9, escape_forward: 2, spin_turns: 36 }
    }
}

/// What the navigator does this step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Override {
    /// Ask the policy.
    Policy,
    /// Take this action instead of asking the policy; with `reset` (the escape's last action),
    /// clear the policy's memory now, so that it starts afresh from where the escape ends.
    Take { action: Action, reset: bool },
}

/// The watchdog's state over one episode.
#[derive(Clone, Debug)]
pub struct Unstick {
    params: UnstickParams,
    recent: VecDeque<bool>,
    spins: u32,
    escape: VecDeque<Action>,
    next_left: bool,
    escapes: usize,
}

impl Unstick {
    /// A fresh watchdog.
    pub fn new(params: UnstickParams) -> Self {
        Self {
            params,
            recent: VecDeque::with_capacity(params.window + 1),
            spins: 0,
            escape: VecDeque::new(),
            next_left: true,
            escapes: 0,
        }
    }

    /// Before the policy is asked: whether an escape is under way.
    pub fn before(&mut self) -> Override {
        match self.escape.pop_front() {
            Some(action) => Override::Take { action, reset: self.escape.is_empty() },
            None => Override::Policy,
        }
    }

    /// The policy chose `a`: the action to take instead after a full circle of turns in place
    /// (`Some(Forward)`; the caller clears the policy's memory), else `None`.
    pub fn after_policy(&mut self, a: Action) -> Option<Action> {
        self.spins = if matches!(a, Action::Left | Action::Right) { self.spins + 1 } else { 0 };
        if self.spins >= self.params.spin_turns {
            self.spins = 0;
            self.escapes += 1;
            return Some(Action::Forward);
        }
        None
    }

    /// The step's outcome: `action` was taken and the odometry reports `moved_m` (step length
    /// `step_m`). Starts an escape when the robot has been blocked too often.
    pub fn observe(&mut self, action: Action, moved_m: f64, step_m: f64) {
        if !self.escape.is_empty() {
            return;
        }
        self.recent.push_back(action == Action::Forward && moved_m < 0.5 * step_m);
        if self.recent.len() > self.params.window {
            self.recent.pop_front();
        }
        if self.recent.iter().filter(|&&b| b).count() >= self.params.blocked {
            let turn = if self.next_left { Action::Left } else { Action::Right };
            self.next_left = !self.next_left;
            self.escape.extend(std::iter::repeat_n(turn, self.params.escape_turns));
            self.escape.extend(std::iter::repeat_n(Action::Forward, self.params.escape_forward));
            self.recent.clear();
            self.spins = 0;
            self.escapes += 1;
        }
    }

    /// Escapes and spin breaks so far.
    pub fn escapes(&self) -> usize {
        self.escapes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const STEP: f64 = 0.25;

    fn drain(u: &mut Unstick) -> Vec<(Action, bool)> {
        let mut out = Vec::new();
        while let Override::Take { action, reset } = u.before() {
            out.push((action, reset));
            u.observe(action, 0.0, STEP);
        }
        out
    }

    #[test]
    fn free_driving_and_turning_are_left_alone() {
        let mut u = Unstick::new(UnstickParams::default());
        for k in 0..200 {
            assert_eq!(u.before(), Override::Policy);
            let a = if k % 3 == 0 { Action::Left } else { Action::Forward };
            assert_eq!(u.after_policy(a), None);
            u.observe(a, if a == Action::Forward { 0.24 } else { 0.0 }, STEP);
        }
        assert_eq!(u.escapes(), 0);
    }

    #[test]
    fn blocked_steps_start_an_escape_that_alternates_sides() {
        let p = UnstickParams::default();
        let mut u = Unstick::new(p);
        // Five blocked forwards among turns: not yet.
        for a in
            [Action::Forward, Action::Left, Action::Forward, Action::Forward, Action::Right, Action::Forward]
        {
            u.observe(a, 0.01, STEP);
        }
        u.observe(Action::Forward, 0.01, STEP);
        assert_eq!(u.before(), Override::Policy);
        // The sixth within ten steps.
        u.observe(Action::Forward, 0.05, STEP);
        let first = drain(&mut u);
        assert_eq!(first.len(), p.escape_turns + p.escape_forward);
        assert!(first[..p.escape_turns].iter().all(|&(a, r)| a == Action::Left && !r));
        assert_eq!(first[p.escape_turns], (Action::Forward, false));
        assert_eq!(*first.last().unwrap(), (Action::Forward, true), "memory cleared at the end");
        // The escape's own blocked steps do not count; the next escape turns the other way.
        assert_eq!(u.before(), Override::Policy);
        for _ in 0..p.blocked {
            u.observe(Action::Forward, 0.0, STEP);
        }
        let second = drain(&mut u);
        assert!(second[..p.escape_turns].iter().all(|&(a, _)| a == Action::Right));
        assert_eq!(u.escapes(), 2);
    }

    #[test]
    fn a_slowed_step_is_not_blocked_and_old_blocks_expire() {
        let mut u = Unstick::new(UnstickParams::default());
        for _ in 0..50 {
            // Half a step or more counts as moving.
            u.observe(Action::Forward, 0.13, STEP);
        }
        assert_eq!(u.before(), Override::Policy);
        // Five blocked, then ten free: the window forgets them.
        for k in 0..100 {
            let moved = if k % 15 < 5 { 0.0 } else { 0.25 };
            u.observe(Action::Forward, moved, STEP);
            assert_eq!(u.before(), Override::Policy, "step {k}");
        }
    }

    #[test]
    fn a_full_circle_in_place_drives_forward() {
        let p = UnstickParams::default();
        let mut u = Unstick::new(p);
        for k in 1..p.spin_turns {
            assert_eq!(u.after_policy(if k % 2 == 0 { Action::Left } else { Action::Right }), None);
        }
        assert_eq!(u.after_policy(Action::Left), Some(Action::Forward));
        // A forward in between restarts the count.
        for _ in 1..p.spin_turns {
            assert_eq!(u.after_policy(Action::Left), None);
        }
        assert_eq!(u.after_policy(Action::Forward), None);
        assert_eq!(u.after_policy(Action::Left), None);
    }
}
