//! The operator's side of a run: the user command of each tick.

use bound_types::bound::{StateEstimate, UserCommand};

/// Stand for `stand_s`, then bound with `template`, the command ramping to `speed`
/// (by time at `ramp` m/s², or after every flight with the authors' ramp) and the yaw rate
/// with it, then taking each of `steps` as it comes: what an operator's stick sends, unshaped.
#[derive(Debug, Clone, Default)]
pub struct Scenario {
    pub template: i8,
    /// Top commanded speed, m/s.
    pub speed: f64,
    /// Time ramp of the command, m/s² (unless `flights` is set).
    pub ramp: f64,
    pub stand_s: f64,
    /// The control tick, s.
    pub dt: f64,
    /// The authors' ramp instead of the time ramp: the command grows after every flight.
    pub flights: Option<FlightRamp>,
    /// Yaw rate at the top speed, rad/s: it ramps in with the speed (all of it at once when
    /// the top speed is 0).
    pub yaw_rate: f64,
    /// Later commands, each in force from its time on (in time order).
    pub steps: Vec<CommandStep>,
}

/// A command the operator sends at once: from `at_s` after bounding began, `vx_mps` and
/// `yaw_radps` replace the ramp's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandStep {
    pub at_s: f64,
    pub vx_mps: f64,
    pub yaw_radps: f64,
}

/// The authors' speed ramp (control.md): +0.01 m/s after each of the first 20
/// flights (all four feet off the ground), +0.008 up to the 100th, then +0.006.
#[derive(Debug, Clone, Default)]
pub struct FlightRamp {
    pub flights: u32,
    pub v_mps: f64,
    /// Ticks the feet have been off the ground so far (0 on the ground).
    airborne_ticks: u32,
}

/// Contact estimate below which a foot counts as off the ground.
const AIRBORNE_CONTACT: f32 = 0.5;
/// A flight counts once all four feet have been off the ground this many ticks: feet
/// bouncing at a touchdown (1-3 ms off) are not flights (the gait's flights last 26 ms).
/// Measured: without it the ramp ran ahead from 2 m/s, when the front feet began to bounce.
const FLIGHT_MIN_TICKS: u32 = 5;

impl FlightRamp {
    fn step_mps(&self) -> f64 {
        match self.flights {
            0..20 => 0.01,
            20..100 => 0.008,
            _ => 0.006,
        }
    }

    /// Takes one tick's estimate; counts a flight when all four feet have been off the
    /// ground for FLIGHT_MIN_TICKS.
    pub fn observe(&mut self, contact: &[f32; 4], top_mps: f64) {
        let airborne = contact.iter().all(|c| *c < AIRBORNE_CONTACT);
        self.airborne_ticks = if airborne { self.airborne_ticks + 1 } else { 0 };
        if self.airborne_ticks == FLIGHT_MIN_TICKS {
            self.v_mps = (self.v_mps + self.step_mps()).min(top_mps);
            self.flights += 1;
        }
    }
}

impl Scenario {
    /// Whether the robot bounds at `tick` (after standing).
    pub fn bounding_at(&self, tick: i64) -> bool {
        tick as f64 * self.dt >= self.stand_s
    }

    /// The user command of `tick`.
    pub fn user(&self, tick: i64) -> UserCommand {
        let t = tick as f64 * self.dt;
        let bounding = self.bounding_at(tick);
        let v = match (&self.flights, bounding) {
            (_, false) => 0.0,
            (Some(f), true) => f.v_mps,
            (None, true) => ((t - self.stand_s) * self.ramp).min(self.speed),
        };
        let yaw = match (bounding, self.speed > 0.0) {
            (false, _) => 0.0,
            (true, true) => self.yaw_rate * (v / self.speed).min(1.0),
            (true, false) => self.yaw_rate,
        };
        let since_s = t - self.stand_s;
        let (v, yaw) = match self.steps.iter().rev().find(|s| bounding && since_s >= s.at_s) {
            Some(step) => (step.vx_mps, step.yaw_radps),
            None => (v, yaw),
        };
        UserCommand {
            utime: (t * 1e6).round() as i64,
            mode: if bounding { UserCommand::MODE_BOUND } else { UserCommand::MODE_STAND },
            template_id: self.template,
            vx_mps: v as f32,
            yaw_rate_radps: yaw as f32,
            ..Default::default()
        }
    }

    /// Follows the run (the flight ramp counts flights from the estimates).
    pub fn observe(&mut self, tick: i64, estimate: &StateEstimate) {
        let bounding = self.bounding_at(tick);
        if let (Some(f), true) = (&mut self.flights, bounding) {
            f.observe(&estimate.contact, self.speed);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_flight_ramp_counts_real_flights_not_bounces() {
        let (air, ground) = ([0.0f32; 4], [1.0f32, 1.0, 0.0, 0.0]);
        let mut ramp = FlightRamp::default();
        let feed = |ramp: &mut FlightRamp, contact: &[f32; 4], ticks: usize| {
            for _ in 0..ticks {
                ramp.observe(contact, 4.0);
            }
        };
        // A touchdown bounce: 3 ticks off, then down again.
        feed(&mut ramp, &air, 3);
        feed(&mut ramp, &ground, 50);
        assert_eq!(ramp.flights, 0, "a bounce is not a flight");
        // 25 strides' flights of 26 ticks each.
        for _ in 0..25 {
            feed(&mut ramp, &air, 26);
            feed(&mut ramp, &ground, 104);
        }
        assert_eq!(ramp.flights, 25, "one count per flight");
        assert!((ramp.v_mps - (20.0 * 0.01 + 5.0 * 0.008)).abs() < 1e-12, "authors' steps: {}", ramp.v_mps);
    }

    #[test]
    fn the_time_ramp_stands_then_ramps_to_the_top() {
        let sc = Scenario { template: 2, speed: 1.0, ramp: 0.5, stand_s: 2.0, dt: 0.001, ..Default::default() };
        assert_eq!(sc.user(1999).mode, UserCommand::MODE_STAND);
        assert_eq!(sc.user(1999).vx_mps, 0.0);
        assert_eq!(sc.user(3000).mode, UserCommand::MODE_BOUND);
        assert!((sc.user(3000).vx_mps - 0.5).abs() < 1e-6);
        assert_eq!(sc.user(9000).vx_mps, 1.0);
        assert_eq!(sc.user(3000).utime, 3_000_000);
    }

    #[test]
    fn the_yaw_rate_ramps_with_the_speed_and_steps_replace_the_ramp() {
        let steps = vec![
            CommandStep { at_s: 4.0, vx_mps: 0.0, yaw_radps: 0.0 },
            CommandStep { at_s: 5.0, vx_mps: 2.0, yaw_radps: -0.5 },
        ];
        let sc =
            Scenario { speed: 1.0, ramp: 0.5, stand_s: 2.0, dt: 0.001, yaw_rate: 1.0, steps, ..Default::default() };
        assert_eq!(sc.user(1000).yaw_rate_radps, 0.0, "standing: no turn");
        assert!((sc.user(3000).yaw_rate_radps - 0.5).abs() < 1e-6, "half the speed, half the turn");
        assert_eq!(sc.user(5000).yaw_rate_radps, 1.0);
        assert_eq!((sc.user(6000).vx_mps, sc.user(6000).yaw_rate_radps), (0.0, 0.0), "the first step");
        assert_eq!((sc.user(7000).vx_mps, sc.user(7000).yaw_rate_radps), (2.0, -0.5), "the second");
        let turn_in_place = Scenario { speed: 0.0, stand_s: 1.0, dt: 0.001, yaw_rate: 0.3, ..Default::default() };
        assert!((turn_in_place.user(1500).yaw_rate_radps - 0.3).abs() < 1e-6);
    }
}
