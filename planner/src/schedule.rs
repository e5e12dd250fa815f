//! Which ticks the planner answers, for every loop that runs it.
//!
//! The planner runs at `[planner] rate_hz` on a tick of `[sim] dt_s` (the
//! robot's control tick): it answers every `every_ticks`-th state estimate
//! (every second at the authors' 500 Hz on a 1 kHz tick), and the
//! controller answers state `k` with the plan of the last planned tick
//! before `k`. The in-process stack, the `planner` process and the `wbc`
//! process in lockstep all take the schedule from here.

/// The plan schedule (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlanSchedule {
    every_ticks: i64,
}

impl PlanSchedule {
    /// Plans at `plan_rate_hz` on a tick of `tick_s` seconds (at least every tick).
    pub fn new(plan_rate_hz: f64, tick_s: f64) -> PlanSchedule {
        let every = (1.0 / (plan_rate_hz * tick_s)).round();
        PlanSchedule { every_ticks: if every.is_finite() { (every as i64).max(1) } else { 1 } }
    }

    /// From `[planner] rate_hz` and `[sim] dt_s`.
    pub fn from_config(c: &bound_config::Config) -> Result<PlanSchedule, bound_config::ConfigError> {
        Ok(PlanSchedule::new(c.key("planner", "rate_hz")?, c.key("sim", "dt_s")?))
    }

    /// The defaults: 500 Hz plans on a 1 kHz tick.
    pub fn defaults() -> PlanSchedule {
        PlanSchedule::from_config(&bound_config::Config::defaults()).expect("the bundled config has both keys")
    }

    /// Ticks between two plans.
    pub fn every_ticks(&self) -> i64 {
        self.every_ticks
    }

    /// Whether the planner answers the estimate of `tick`.
    pub fn plans_at(&self, tick: i64) -> bool {
        tick.rem_euclid(self.every_ticks) == 0
    }

    /// The tick of the plan that the state of `tick` is answered with: the last
    /// planned tick before it (none for the first state).
    pub fn plan_for_state(&self, tick: i64) -> Option<i64> {
        (tick >= 1).then(|| (tick - 1) / self.every_ticks * self.every_ticks)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_authors_rate_plans_every_second_tick_and_states_use_the_last_plan_before_them() {
        let s = PlanSchedule::defaults();
        assert_eq!(s.every_ticks(), 2);
        assert!(s.plans_at(0) && !s.plans_at(1) && s.plans_at(2));
        assert_eq!(s.plan_for_state(0), None);
        assert_eq!(s.plan_for_state(1), Some(0));
        assert_eq!(s.plan_for_state(2), Some(0));
        assert_eq!(s.plan_for_state(3), Some(2));
        // A 2 ms tick (the driver at 500 Hz): the planner answers every tick.
        let slow = PlanSchedule::new(500.0, 0.002);
        assert_eq!(slow.every_ticks(), 1);
        assert_eq!(slow.plan_for_state(3), Some(2));
        // 250 Hz on 1 kHz: every fourth.
        assert_eq!(PlanSchedule::new(250.0, 0.001).plan_for_state(7), Some(4));
    }
}
