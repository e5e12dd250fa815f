//! Command shaping: the operator's forward speed and yaw rate, limited in acceleration
//! and jerk before the templates see them.
//!
//! A stick goes from rest to full in one frame, and so can `bound send` or a script. The
//! templates and the gait follow a command well only when it moves no faster than the robot
//! can change its momentum, so the planner tracks every command through a [`Shaper`]:
//! a jerk-limited follower that reaches a new target without overshoot. Whatever sent the
//! command, the robot meets it at `[planner] command_accel_mps2` and
//! `command_jerk_mps3` (and their yaw counterparts).

/// How fast a shaped command may change: the largest first and second derivative, in the
/// command's unit per s and per s².
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShapeLimits {
    pub accel_per_s: f64,
    pub jerk_per_s2: f64,
}

impl ShapeLimits {
    /// The time a shaped command takes from rest at one value to rest at another `change`
    /// away, s: an acceleration ramp up and down, with a cruise at the limit between when
    /// the change is large enough.
    pub fn settle_s(&self, change: f64) -> f64 {
        let (a, j, d) = (self.accel_per_s, self.jerk_per_s2, change.abs());
        if d <= a * a / j {
            2.0 * (d / j).sqrt()
        } else {
            d / a + a / j
        }
    }
}

/// One shaped signal: its value and its rate of change.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Shaper {
    value: f64,
    rate_per_s: f64,
}

/// Closer than this to the target, and slower than [`SETTLED_RATE`], a shaper is on it.
const SETTLED_GAP: f64 = 1e-6;
const SETTLED_RATE: f64 = 1e-6;

impl Shaper {
    /// The shaped value now.
    pub fn value(&self) -> f64 {
        self.value
    }

    /// Its rate of change now, per s.
    pub fn rate_per_s(&self) -> f64 {
        self.rate_per_s
    }

    /// At rest at `value` (a restart, or a robot standing still).
    pub fn reset(&mut self, value: f64) {
        *self = Shaper { value, rate_per_s: 0.0 };
    }

    /// One step of `dt_s` toward `target`; returns the shaped value.
    ///
    /// The rate aims at the largest from which braking at the jerk limit, one step at a
    /// time, still stops on the target (`sqrt(2 j |gap|)` less the half step a discrete
    /// brake adds), capped at the acceleration limit; it moves toward that aim by at most
    /// `j dt`. A step that reaches the target from a rate the jerk limit can stop in one
    /// step lands on it at rest.
    pub fn step(&mut self, target: f64, dt_s: f64, limits: &ShapeLimits) -> f64 {
        let gap = target - self.value;
        if gap.abs() < SETTLED_GAP && self.rate_per_s.abs() < SETTLED_RATE {
            self.reset(target);
            return self.value;
        }
        let (a, j) = (limits.accel_per_s, limits.jerk_per_s2);
        let rate_step = j * dt_s;
        let rate_before = self.rate_per_s;
        let brake = (rate_step * rate_step / 4.0 + 2.0 * j * gap.abs()).sqrt() - rate_step / 2.0;
        let aim = (gap.signum() * brake).clamp(-a, a);
        self.rate_per_s += (aim - self.rate_per_s).clamp(-rate_step, rate_step);
        let next = self.value + self.rate_per_s * dt_s;
        let reaches = (target - next) * gap <= 0.0;
        if reaches && rate_before.abs() <= rate_step * (1.0 + 1e-9) {
            self.reset(target);
        } else {
            self.value = next;
        }
        self.value
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.002;
    const LIMITS: ShapeLimits = ShapeLimits { accel_per_s: 1.0, jerk_per_s2: 2.0 };

    /// Steps of `s` toward `target` for `t_s`, with each step's value, rate and acceleration.
    fn follow(s: &mut Shaper, target: f64, t_s: f64) -> Vec<(f64, f64, f64)> {
        let mut out = Vec::new();
        for _ in 0..(t_s / DT).round() as usize {
            let rate_before = s.rate_per_s();
            s.step(target, DT, &LIMITS);
            out.push((s.value(), s.rate_per_s(), (s.rate_per_s() - rate_before) / DT));
        }
        out
    }

    #[test]
    fn a_step_is_met_within_the_acceleration_and_jerk_limits_and_without_overshoot() {
        let mut s = Shaper::default();
        let path = follow(&mut s, 3.0, 6.0);
        for &(v, rate, jerk) in &path {
            assert!(v <= 3.0 + 1e-12, "overshoot to {v}");
            assert!(rate.abs() <= LIMITS.accel_per_s + 1e-9, "acceleration {rate}");
            assert!(jerk.abs() <= LIMITS.jerk_per_s2 + 1e-6, "jerk {jerk}");
        }
        assert_eq!(s.value(), 3.0, "settled on the target");
        assert_eq!(s.rate_per_s(), 0.0);
    }

    #[test]
    fn it_settles_in_the_time_settle_s_gives() {
        for change in [0.05, 0.3, 0.5, 2.0, 3.0] {
            let mut s = Shaper::default();
            let path = follow(&mut s, change, 10.0);
            let settled = path.iter().position(|&(v, r, _)| v == change && r == 0.0).expect("settles");
            let t_s = (settled + 1) as f64 * DT;
            let predicted = LIMITS.settle_s(change);
            assert!((t_s - predicted).abs() < 0.05 * predicted + 0.02, "{change}: {t_s} s against {predicted} s");
        }
    }

    #[test]
    fn a_reversal_mid_way_brakes_through_zero_and_reaches_the_new_target() {
        let mut s = Shaper::default();
        follow(&mut s, 1.0, 0.8);
        assert!(s.rate_per_s() > 0.5, "still accelerating: {}", s.rate_per_s());
        let path = follow(&mut s, -1.0, 6.0);
        let jerk = path.iter().map(|p| p.2.abs()).fold(0.0, f64::max);
        assert!(jerk <= LIMITS.jerk_per_s2 + 1e-6, "jerk {jerk}");
        assert_eq!(s.value(), -1.0);
    }

    #[test]
    fn a_target_it_is_on_leaves_it_alone() {
        let mut s = Shaper::default();
        s.reset(2.0);
        assert!(follow(&mut s, 2.0, 1.0).iter().all(|&(v, r, _)| v == 2.0 && r == 0.0));
    }

    proptest::proptest! {
        /// Whatever the operator does (any targets, held for any time), the shaped command
        /// stays within both limits and, given time, settles on the last target.
        #[test]
        fn any_command_sequence_is_followed_within_the_limits(
            targets in proptest::collection::vec((-4.0f64..4.0, 0.0f64..3.0), 1..6),
        ) {
            let mut s = Shaper::default();
            for &(target, hold_s) in &targets {
                for (_, rate, jerk) in follow(&mut s, target, hold_s) {
                    proptest::prop_assert!(rate.abs() <= LIMITS.accel_per_s + 1e-9, "acceleration {}", rate);
                    proptest::prop_assert!(jerk.abs() <= LIMITS.jerk_per_s2 + 1e-6, "jerk {}", jerk);
                }
            }
            let last = targets.last().unwrap().0;
            follow(&mut s, last, 12.0);
            proptest::prop_assert_eq!(s.value(), last);
        }
    }
}
