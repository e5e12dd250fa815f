//! A ceiling on the forward speed the templates are given, where the stance joints reach
//! the velocity limit (ours; issue 15).
//!
//! A stance foot stands still and the hip passes over it: the thigh turns at about
//! `v / h` plus the trunk's pitch rate, whatever the plan asks. The swing planner
//! ([`crate::joint_speed`]) keeps the swings within the URDF's limit, but nothing in a plan can
//! slow a stance joint except a lower speed. [`SpeedGovernor`] watches the stance legs' joint
//! rates in the estimate: while one of them has turned faster than `limit_radps` for
//! `sustain_s` (a single-tick spike of a foot losing contact is not a speed the template asks
//! for), the ceiling falls at `fall_mps2`, starting from the stride-averaged speed; once a
//! whole stride's stance joints stayed under `release_radps` it rises again at `rise_mps2`, and
//! it goes when it passes the command. Between the two levels it holds.

use std::collections::VecDeque;

/// The governor's settings (`[planner] speed_governor_*`; see config/bound.toml).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GovernorLimits {
    /// Over this, held for `sustain_s`, the ceiling falls, rad/s.
    pub limit_radps: f64,
    /// Under this for a whole stride, the ceiling rises, rad/s.
    pub release_radps: f64,
    /// How long a stance joint must stay over `limit_radps` to count, s.
    pub sustain_s: f64,
    /// How fast the ceiling falls while over the limit, m/s².
    pub fall_mps2: f64,
    /// How fast it rises after a stride under the release level, m/s².
    pub rise_mps2: f64,
    /// The share of the speed the ceiling drops at once when the joints first pass the limit
    /// (0: it only falls at `fall_mps2`). A crouched stance that rides the limit does not let go
    /// at a speed a little lower than the one that brought it on.
    pub backoff: f64,
}

/// The ceiling's state.
#[derive(Debug, Clone)]
pub struct SpeedGovernor {
    pub limits: GovernorLimits,
    /// The forward speeds it may hold the templates to, m/s (None: no ceiling).
    ceiling_mps: Option<f64>,
    /// The stance joints' fastest rate at each recent step, (time s, rad/s), as long as
    /// `sustain_s` or a stride, whichever is longer.
    recent: VecDeque<(f64, f64)>,
    /// Steps at which the ceiling fell (the joints over the limit), for the heartbeat.
    pub governed_steps: u64,
    /// Whether the last step was over the limit (a back-off is taken once per episode).
    over: bool,
}

impl SpeedGovernor {
    pub fn new(limits: GovernorLimits) -> Self {
        Self { limits, ceiling_mps: None, recent: VecDeque::new(), governed_steps: 0, over: false }
    }

    /// Forgets the ceiling and the recent rates (standing, a gait starting over).
    pub fn reset(&mut self) {
        self.ceiling_mps = None;
        self.recent.clear();
        self.over = false;
    }

    /// The ceiling now, m/s (None: none).
    pub fn ceiling_mps(&self) -> Option<f64> {
        self.ceiling_mps
    }

    /// One step at `t_s`: `stance_joint_radps` is the fastest |dq| among the stance legs'
    /// joints now (0 with none in stance), `average_mps` the stride-averaged forward speed,
    /// `stride_s` the stride period. Returns the command held under the ceiling, m/s.
    pub fn step(
        &mut self,
        t_s: f64,
        dt_s: f64,
        stance_joint_radps: f64,
        command_mps: f64,
        average_mps: f64,
        stride_s: f64,
    ) -> f64 {
        if !(stance_joint_radps.is_finite() && average_mps.is_finite() && command_mps.is_finite()) {
            return self.bounded(command_mps);
        }
        self.recent.push_back((t_s, stance_joint_radps));
        let keep_s = self.limits.sustain_s.max(stride_s);
        while self.recent.front().is_some_and(|&(t, _)| t < t_s - keep_s) {
            self.recent.pop_front();
        }
        let dt_s = dt_s.max(0.0);
        let over = self.sustained_radps(t_s) > self.limits.limit_radps;
        let first = over && !self.over;
        self.over = over;
        if over {
            self.governed_steps += 1;
            let mut from = self.ceiling_mps.unwrap_or(average_mps).min(average_mps.max(0.0));
            if first {
                from *= 1.0 - self.limits.backoff;
            }
            self.ceiling_mps = Some((from - self.limits.fall_mps2 * dt_s).max(0.0));
        } else if let Some(c) = self.ceiling_mps {
            if self.stride_is_full(t_s, stride_s) && self.stride_peak_radps() < self.limits.release_radps {
                let raised = c + self.limits.rise_mps2 * dt_s;
                self.ceiling_mps = (raised < command_mps).then_some(raised);
            }
        }
        self.bounded(command_mps)
    }

    fn bounded(&self, command_mps: f64) -> f64 {
        self.ceiling_mps.map_or(command_mps, |c| command_mps.min(c))
    }

    /// The lowest rate over the last `sustain_s`: how fast the joints have turned throughout it
    /// (0 until the rates recorded span that long).
    fn sustained_radps(&self, t_s: f64) -> f64 {
        // Half a microsecond of slack for the sum of float steps.
        let from = t_s - self.limits.sustain_s - 5e-7;
        if self.recent.front().is_none_or(|&(t, _)| t > from + 1e-6) {
            return 0.0;
        }
        self.recent.iter().rev().take_while(|&&(t, _)| t >= from).map(|&(_, r)| r).fold(f64::INFINITY, f64::min)
    }

    fn stride_peak_radps(&self) -> f64 {
        self.recent.iter().map(|&(_, r)| r).fold(0.0, f64::max)
    }

    /// Whether the recent rates span a whole stride (a ceiling is not raised on less).
    fn stride_is_full(&self, t_s: f64, stride_s: f64) -> bool {
        self.recent.front().is_some_and(|&(t, _)| t <= t_s - 0.9 * stride_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.002;
    const STRIDE: f64 = 0.26;

    fn governor() -> SpeedGovernor {
        SpeedGovernor::new(GovernorLimits {
            limit_radps: 20.0,
            release_radps: 19.0,
            sustain_s: 0.004,
            fall_mps2: 0.5,
            rise_mps2: 0.05,
            backoff: 0.0,
        })
    }

    /// Runs `seconds` at a constant joint rate, command and average; returns the last output.
    fn run(g: &mut SpeedGovernor, t0: f64, seconds: f64, rate: f64, cmd: f64, avg: f64) -> (f64, f64) {
        let mut t = t0;
        let mut out = cmd;
        while t < t0 + seconds {
            out = g.step(t, DT, rate, cmd, avg, STRIDE);
            t += DT;
        }
        (t, out)
    }

    #[test]
    fn under_the_limit_the_command_passes() {
        let mut g = governor();
        let (_, out) = run(&mut g, 0.0, 2.0, 19.5, 3.5, 3.4);
        assert_eq!(out, 3.5);
        assert_eq!(g.ceiling_mps(), None);
    }

    #[test]
    fn held_over_the_limit_the_ceiling_falls_from_the_average_speed() {
        let mut g = governor();
        let (_, out) = run(&mut g, 0.0, 0.2, 21.0, 3.5, 3.3);
        // 0.2 s at 0.5 m/s² from 3.3 m/s, less the first sustain_s.
        assert!(out < 3.3 && out > 3.3 - 0.5 * 0.2 - 1e-9, "{out}");
        assert!(g.governed_steps > 90);
    }

    #[test]
    fn a_single_tick_spike_is_not_a_speed() {
        let mut g = governor();
        let mut t = 0.0;
        for k in 0..500 {
            let rate = if k % 50 == 0 { 30.0 } else { 15.0 };
            g.step(t, DT, rate, 3.5, 3.4, STRIDE);
            t += DT;
        }
        assert_eq!(g.ceiling_mps(), None);
    }

    #[test]
    fn between_the_levels_it_holds_and_under_release_it_rises_and_goes() {
        let mut g = governor();
        let (t, _) = run(&mut g, 0.0, 0.1, 21.0, 3.5, 3.3);
        let held = g.ceiling_mps().expect("a ceiling");
        let (t, out) = run(&mut g, t, 1.0, 19.5, 3.5, 3.3);
        assert_eq!(g.ceiling_mps(), Some(held), "between 19 and 20 rad/s it holds");
        assert_eq!(out, held);
        let (t, _) = run(&mut g, t, 1.0, 18.0, 3.5, 3.3);
        let raised = g.ceiling_mps().expect("still under the command");
        // A stride to learn the rates are low, then 0.05 m/s² for the rest.
        assert!(raised > held + 0.05 * 0.6 && raised < held + 0.05 * 1.0 + 1e-9, "{held} -> {raised}");
        let (_, out) = run(&mut g, t, 10.0, 18.0, 3.5, 3.3);
        assert_eq!((g.ceiling_mps(), out), (None, 3.5), "past the command the ceiling goes");
    }

    #[test]
    fn each_episode_over_the_limit_backs_off_once() {
        let mut g = governor();
        g.limits.backoff = 0.1;
        let (t, _) = run(&mut g, 0.0, 0.01, 21.0, 3.5, 3.0);
        let first = g.ceiling_mps().expect("a ceiling");
        // 10 % off 3 m/s at once, then the fall for the few steps since.
        assert!(first < 2.7 && first > 2.7 - 0.5 * 0.01 - 1e-9, "{first}");
        let (t, _) = run(&mut g, t, 0.1, 19.5, 3.5, 3.0);
        let (_, _) = run(&mut g, t, 0.01, 21.0, 3.5, 3.0);
        let second = g.ceiling_mps().expect("a ceiling");
        assert!(second < first * 0.9 && second > first * 0.9 - 0.5 * 0.01 - 1e-9, "{first} -> {second}");
    }

    #[test]
    fn a_lower_command_passes_under_a_ceiling_and_reset_forgets_it() {
        let mut g = governor();
        let (t, _) = run(&mut g, 0.0, 0.1, 21.0, 3.5, 3.3);
        assert_eq!(g.step(t, DT, 19.5, 2.0, 3.3, STRIDE), 2.0);
        g.reset();
        assert_eq!(g.step(t + DT, DT, 19.5, 3.5, 3.3, STRIDE), 3.5);
    }

    #[test]
    fn non_finite_rates_change_nothing() {
        let mut g = governor();
        assert_eq!(g.step(0.0, DT, f64::NAN, 3.5, 3.3, STRIDE), 3.5);
        assert_eq!(g.ceiling_mps(), None);
    }
}
