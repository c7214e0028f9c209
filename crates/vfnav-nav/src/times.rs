//! Time spent per part of a step.

/// Milliseconds spent per part, summed over steps.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct StepTimes {
    /// Simulator (or robot) step including rendering both cameras; the caller's to fill.
    pub sim_ms: f64,
    /// Image descriptor (image encoder).
    pub describe_ms: f64,
    /// Score map (window or full).
    pub score_ms: f64,
    /// Localizer step.
    pub localize_ms: f64,
    /// Planning.
    pub plan_ms: f64,
    /// Policy.
    pub act_ms: f64,
}

impl std::ops::AddAssign for StepTimes {
    fn add_assign(&mut self, t: Self) {
        self.sim_ms += t.sim_ms;
        self.describe_ms += t.describe_ms;
        self.score_ms += t.score_ms;
        self.localize_ms += t.localize_ms;
        self.plan_ms += t.plan_ms;
        self.act_ms += t.act_ms;
    }
}

impl StepTimes {
    /// The sum of the parts.
    pub fn total_ms(&self) -> f64 {
        self.sim_ms + self.describe_ms + self.score_ms + self.localize_ms + self.plan_ms + self.act_ms
    }
}
