//! The gait schedule: which legs stand and where each is in its phase.

use crate::config::PlannerConfig;
use crate::templates::Template;

/// A periodic gait whose stride and stance may shorten with speed.
///
/// Two ways to keep the hip's travel over a stance foot, `v * stance`, short at
/// speed, each off when its setting is 0 (the defaults: the stride's on for SLIP,
/// the stance's off):
/// - The stride period (`period_sweep_max_m`, for the templates in
///   `period_templates`): above the speed at which the pair with the longer duty
///   would sweep farther, the period shortens to `period_sweep_max_m / (v duty)`
///   (not under `period_min_s`). Duty and offsets stay, so the stances carry the
///   same mean force and the bound keeps its shape, only faster: stride frequency
///   rising with speed, as in running animals.
/// - The stance alone (`stance_sweep_max_m`): the stance lasts
///   `stance_sweep_max_m / v` (not under `stance_min_s`), the swing the rest of the
///   period, and the two flights grow: still a bound with two flight phases.
///
/// The legs turn in stance at about `v / h` (hip) and, at touchdown and lift-off,
/// as fast as the leg's length changes, `v² T_st / 2L` (knee): a shorter stance
/// slows the knee, and the longer swing every joint.
///
/// When the period changes, the stride's origin moves so that every leg goes on from
/// where it was ([`Gait::schedule`]): no jump. With a fixed period the schedule is
/// the same function of time as ever.
#[derive(Debug, Clone, PartialEq)]
pub struct Gait {
    pub period_s: f64,
    /// Fraction of the period each front leg is in stance at low speed.
    pub duty: f64,
    /// The same for the rear legs (`[planner] rear_duty`; the authors': as the front).
    pub rear_duty: f64,
    /// Phase offset of each leg, FR, FL, RR, RL.
    pub offsets: [f64; 4],
    /// The longest hip travel over a stance foot, m; 0: the stance never shortens.
    pub stance_sweep_max_m: f64,
    /// The same for the rear pair alone, m; 0: as `stance_sweep_max_m`.
    pub rear_stance_sweep_max_m: f64,
    /// The shortest stance, s.
    pub stance_min_s: f64,
    /// The longest hip travel over a stance foot the period allows, m; 0: a fixed period.
    pub period_sweep_max_m: f64,
    /// The shortest period, s.
    pub period_min_s: f64,
    /// Whether the period follows the speed now (the running template is in
    /// `period_templates`: [`Gait::set_period_follows_speed`]).
    period_follows_speed: bool,
    /// The time the current stride count started from, s since the gait started, and
    /// the period it runs at (moved at each change of period: [`Gait::schedule`]).
    stride_origin_s: f64,
    origin_period_s: f64,
    /// How fast the gait's speed follows the measured speed, m/s².
    pub speed_rate_mps2: f64,
    /// The forward speed the stance is timed for, m/s (>= 0): the measured one, followed at
    /// `speed_rate_mps2` (the hip's travel over the foot is the robot's speed, not the
    /// command's; a robot that lags its command keeps its stance).
    speed_mps: f64,
}

/// Where one leg is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegPhase {
    pub stance: bool,
    /// Progress through the current stance or swing, 0..1.
    pub phase: f64,
    /// d(phase)/dt, 1/s.
    pub rate_hz: f64,
}

impl Gait {
    /// The bounding gait of the configuration (control.md: T 0.26 s, duty 0.4, offsets 0, 0, 0.5, 0.5).
    pub fn bounding(cfg: &PlannerConfig) -> Gait {
        Gait {
            period_s: cfg.period_s,
            duty: cfg.duty,
            rear_duty: cfg.rear_duty,
            offsets: cfg.offsets,
            stance_sweep_max_m: cfg.stance_sweep_max_m,
            rear_stance_sweep_max_m: cfg.rear_stance_sweep_max_m,
            stance_min_s: cfg.stance_min_s,
            period_sweep_max_m: cfg.period_sweep_max_m,
            period_min_s: cfg.period_min_s,
            period_follows_speed: false,
            stride_origin_s: 0.0,
            origin_period_s: cfg.period_s,
            speed_rate_mps2: cfg.gait_speed_rate_mps2,
            speed_mps: 0.0,
        }
    }

    /// The bounding gait as `template` runs it: its period follows the speed if the
    /// template is in `period_templates`.
    pub fn for_template(cfg: &PlannerConfig, template: Template) -> Gait {
        let mut gait = Gait::bounding(cfg);
        gait.follow_template(cfg, template);
        gait
    }

    /// Runs the gait as `template` does from now on (`period_templates`).
    pub fn follow_template(&mut self, cfg: &PlannerConfig, template: Template) {
        self.set_period_follows_speed(cfg.period_templates.contains(&template));
    }

    /// Lets the period follow the speed (`period_sweep_max_m`) or holds it at `period_s`.
    pub fn set_period_follows_speed(&mut self, follows: bool) {
        self.period_follows_speed = follows;
    }

    /// The stride period at `speed_mps`, s: `period_s`, or shorter where the longer-duty
    /// pair's stance would sweep more than `period_sweep_max_m`.
    pub fn period_s_at(&self, speed_mps: f64) -> f64 {
        let v_duty = speed_mps.abs() * self.duty.max(self.rear_duty);
        if !self.period_follows_speed
            || self.period_sweep_max_m <= 0.0
            || v_duty * self.period_s <= self.period_sweep_max_m
        {
            return self.period_s;
        }
        (self.period_sweep_max_m / v_duty).clamp(self.period_min_s.min(self.period_s), self.period_s)
    }

    /// The stride period now, s.
    pub fn period_now_s(&self) -> f64 {
        self.period_s_at(self.speed_mps)
    }

    /// Starts the stride over at time 0: the front pair touching down.
    pub fn restart_stride(&mut self) {
        self.stride_origin_s = 0.0;
        self.origin_period_s = self.period_now_s();
    }

    /// The schedule at time `t_s` since the gait started, for a caller whose time only
    /// moves on (the planner): where the period has changed since the last call, the
    /// stride's origin first moves so that the stride phase at `t_s` is the one the old
    /// period gave there.
    pub fn schedule(&mut self, t_s: f64) -> [LegPhase; 4] {
        let period = self.period_now_s();
        if period != self.origin_period_s {
            let old = self.origin_period_s;
            let phase = (t_s - self.stride_origin_s).rem_euclid(old) / old;
            self.stride_origin_s = t_s - phase * period;
            self.origin_period_s = period;
        }
        self.at(t_s)
    }

    /// Times the stance for `speed_mps` from now on: at once (`dt_s` None, a gait
    /// starting), else moving toward it at `speed_rate_mps2`, so that a jump in
    /// the speed does not cut a stance short mid-way.
    pub fn follow_speed(&mut self, speed_mps: f64, dt_s: Option<f64>) {
        let target = if speed_mps.is_finite() { speed_mps.abs() } else { self.speed_mps };
        self.speed_mps = match dt_s {
            None => target,
            Some(dt) => {
                let step = self.speed_rate_mps2 * dt.max(0.0);
                self.speed_mps + (target - self.speed_mps).clamp(-step, step)
            }
        };
    }

    /// The speed the stance is timed for, m/s.
    pub fn speed_mps(&self) -> f64 {
        self.speed_mps
    }

    /// The stance fraction at low speed of pair `pair` (0 front, 1 rear).
    pub fn pair_duty(&self, pair: usize) -> f64 {
        if pair == 0 {
            self.duty
        } else {
            self.rear_duty
        }
    }

    /// The longest hip travel over a stance foot of pair `pair`, m (0: no limit).
    pub fn pair_sweep_max_m(&self, pair: usize) -> f64 {
        if pair == 1 && self.rear_stance_sweep_max_m > 0.0 {
            self.rear_stance_sweep_max_m
        } else {
            self.stance_sweep_max_m
        }
    }

    /// The stance duration of pair `pair` (0 front, 1 rear) at `speed_mps`, s.
    pub fn stance_s_at(&self, pair: usize, speed_mps: f64) -> f64 {
        let nominal = self.period_s_at(speed_mps) * self.pair_duty(pair);
        let v = speed_mps.abs();
        let sweep_max = self.pair_sweep_max_m(pair);
        if sweep_max > 0.0 && v * nominal > sweep_max {
            (sweep_max / v).clamp(self.stance_min_s.min(nominal), nominal)
        } else {
            nominal
        }
    }

    /// The stance duration of pair `pair` now, s.
    pub fn stance_s(&self, pair: usize) -> f64 {
        self.stance_s_at(pair, self.speed_mps)
    }

    /// The swing duration of pair `pair` now, s.
    pub fn swing_s(&self, pair: usize) -> f64 {
        self.period_now_s() - self.stance_s(pair)
    }

    /// The schedule at time `t_s` since the gait started, the period in force held:
    /// with t counted from the stride's origin, p = ((t + T - T·offset) mod T) / T;
    /// stance while p < duty.
    pub fn at(&self, t_s: f64) -> [LegPhase; 4] {
        let t = self.period_now_s();
        let since_origin_s = t_s - self.stride_origin_s;
        std::array::from_fn(|i| {
            let pair = pair_of(i);
            let (stance_s, swing_s) = (self.stance_s(pair), self.swing_s(pair));
            let duty = stance_s / t;
            let p = (since_origin_s + t - t * self.offsets[i]).rem_euclid(t) / t;
            if p < duty {
                LegPhase { stance: true, phase: p / duty, rate_hz: 1.0 / stance_s }
            } else {
                LegPhase { stance: false, phase: (p - duty) / (1.0 - duty), rate_hz: 1.0 / swing_s }
            }
        })
    }
}

/// The pair of leg `i` (FR, FL, RR, RL): 0 front, 1 rear.
pub fn pair_of(leg_index: usize) -> usize {
    leg_index / 2
}

/// Standing: every leg in stance, no phase progress.
pub fn standing() -> [LegPhase; 4] {
    [LegPhase { stance: true, phase: 0.0, rate_hz: 0.0 }; 4]
}

/// The schedule corrected by the contact estimate: a leg that lands early
/// (late in swing, contact seen) stands; one that lands late (early in
/// stance, no contact) keeps reaching for the ground without force.
pub fn with_contacts(cfg: &PlannerConfig, scheduled: [LegPhase; 4], contact: &[f32; 4]) -> [LegPhase; 4] {
    let mut out = scheduled;
    for (i, leg) in out.iter_mut().enumerate() {
        let touching = f64::from(contact[i]) >= cfg.contact_threshold;
        if !leg.stance && leg.phase >= cfg.early_touchdown_phase && touching {
            *leg = LegPhase { stance: true, phase: 0.0, rate_hz: 0.0 };
        } else if leg.stance && leg.phase < cfg.late_touchdown_phase && !touching {
            *leg = LegPhase { stance: false, phase: 1.0, rate_hz: 0.0 };
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use bound_model::motor::ActuatorModel;

    /// Stance and flight durations of the preset, found by sampling the schedule.
    #[test]
    fn bounding_preset_has_0_104_s_stance_and_two_0_026_s_flights() {
        let g = Gait::bounding(&PlannerConfig::defaults());
        let dt = 1e-5;
        let n = (g.period_s / dt).round() as usize;
        let (mut front, mut rear, mut flight) = (0usize, 0usize, 0usize);
        let mut flights = 0;
        let mut in_flight = false;
        for k in 0..n {
            let legs = g.at(k as f64 * dt);
            assert_eq!(legs[0].stance, legs[1].stance, "front pair together");
            assert_eq!(legs[2].stance, legs[3].stance, "rear pair together");
            front += usize::from(legs[0].stance);
            rear += usize::from(legs[2].stance);
            let air = legs.iter().all(|l| !l.stance);
            flight += usize::from(air);
            if air && !in_flight {
                flights += 1;
            }
            in_flight = air;
        }
        let s = |c: usize| c as f64 * dt;
        assert!((s(front) - 0.104).abs() < 1e-4 && (s(rear) - 0.104).abs() < 1e-4, "{} {}", s(front), s(rear));
        assert_eq!(flights, 2);
        assert!((s(flight) - 2.0 * 0.026).abs() < 1e-4, "flight {}", s(flight));
        // Phases run 0..1 at the stated rates.
        let l = g.at(0.05)[0];
        assert!(l.stance && (l.phase - 0.05 / 0.104).abs() < 1e-9 && (l.rate_hz - 1.0 / 0.104).abs() < 1e-9);
    }

    #[test]
    fn early_and_late_touchdowns_follow_the_contact_estimate() {
        let cfg = PlannerConfig::defaults();
        let swing_late = LegPhase { stance: false, phase: 0.8, rate_hz: 6.4 };
        let stance_early = LegPhase { stance: true, phase: 0.1, rate_hz: 9.6 };
        let out = with_contacts(&cfg, [swing_late, stance_early, swing_late, stance_early], &[1.0, 0.0, 0.0, 1.0]);
        assert!(out[0].stance, "landed early: stance");
        assert!(!out[1].stance, "not landed yet: no force");
        assert!(!out[2].stance && out[3].stance, "schedule kept where contact agrees");
    }

    /// The gait's stance and flight durations, sampled (s): front stance, rear stance, flights.
    fn sampled(g: &Gait) -> (f64, f64, f64, usize) {
        let dt = 1e-5;
        let n = (g.period_now_s() / dt).round() as usize;
        let (mut front, mut rear, mut flight, mut flights, mut in_flight) = (0usize, 0usize, 0usize, 0, false);
        for k in 0..n {
            let legs = g.at(k as f64 * dt);
            front += usize::from(legs[0].stance);
            rear += usize::from(legs[2].stance);
            let air = legs.iter().all(|l| !l.stance);
            flight += usize::from(air);
            flights += usize::from(air && !in_flight);
            in_flight = air;
        }
        (front as f64 * dt, rear as f64 * dt, flight as f64 * dt, flights)
    }

    #[test]
    fn at_speed_the_stance_shortens_to_its_sweep_and_the_flights_take_the_rest() {
        let cfg = PlannerConfig { stance_sweep_max_m: 0.3, ..PlannerConfig::defaults() };
        let mut g = Gait::bounding(&cfg);
        // Below 0.3 / 0.104 = 2.88 m/s: the authors' stance.
        for v in [0.0, 1.0, 2.8, -2.8] {
            assert!((g.stance_s_at(0, v) - 0.104).abs() < 1e-12, "{v}: {}", g.stance_s_at(0, v));
        }
        // Above: the hip travels 0.3 m over the foot, down to the shortest stance.
        assert!((g.stance_s_at(0, 4.0) - 0.075).abs() < 1e-12);
        assert!((g.stance_s_at(0, -4.0) - 0.075).abs() < 1e-12, "backwards too");
        assert!((g.stance_s_at(0, 6.0) - 0.06).abs() < 1e-12, "stance_min_s");
        g.follow_speed(4.0, None);
        let (front, rear, flight, flights) = sampled(&g);
        assert!((front - 0.075).abs() < 1e-4 && (rear - 0.075).abs() < 1e-4, "{front} {rear}");
        assert_eq!(flights, 2, "still a bound with two flights");
        assert!((flight - (0.26 - 2.0 * 0.075)).abs() < 1e-4, "{flight}");
        let l = g.at(0.03)[0];
        assert!(l.stance && (l.phase - 0.4).abs() < 1e-9 && (l.rate_hz - 1.0 / 0.075).abs() < 1e-9);
        assert!((g.swing_s(0) - 0.185).abs() < 1e-12 && (g.swing_s(1) - 0.185).abs() < 1e-12);
        // Off (the default): the authors' stance at any speed.
        let authors = Gait::bounding(&PlannerConfig::defaults());
        assert_eq!(authors.stance_s_at(0, 4.0), authors.stance_s_at(0, 0.0));
        assert!((authors.stance_s_at(1, 4.0) - 0.104).abs() < 1e-12);
    }

    #[test]
    fn the_rear_pair_keeps_its_own_stance_and_the_bound_its_two_flights() {
        let cfg =
            PlannerConfig { duty: 0.35, rear_duty: 0.5, offsets: [0.0, 0.0, 0.45, 0.45], ..PlannerConfig::defaults() };
        let g = Gait::bounding(&cfg);
        let (front, rear, flight, flights) = sampled(&g);
        assert!((front - 0.35 * 0.26).abs() < 1e-4 && (rear - 0.5 * 0.26).abs() < 1e-4, "{front} {rear}");
        assert_eq!(flights, 2);
        // Front stance 0-0.35, flight to 0.45, rear stance to 0.95, flight to 1.
        assert!((flight - 0.15 * 0.26).abs() < 1e-4, "{flight}");
        let rear_leg = g.at(0.45 * 0.26 + 0.013)[2];
        assert!(rear_leg.stance && (rear_leg.phase - 0.1).abs() < 1e-6 && (rear_leg.rate_hz - 1.0 / 0.13).abs() < 1e-9);
        assert!((g.swing_s(0) - 0.65 * 0.26).abs() < 1e-12 && (g.swing_s(1) - 0.13).abs() < 1e-12);
        // The speed cap shortens each pair's stance from its own.
        let capped = Gait { stance_sweep_max_m: 0.3, ..g };
        assert!((capped.stance_s_at(1, 3.0) - 0.1).abs() < 1e-12, "{}", capped.stance_s_at(1, 3.0));
        assert!((capped.stance_s_at(0, 3.0) - 0.091).abs() < 1e-12, "the front's 0.091 s sweeps 0.27 m: kept");
        // A cap on the rear alone leaves the front's stance.
        let rear_capped = Gait { rear_stance_sweep_max_m: 0.3, ..g };
        assert!((rear_capped.stance_s_at(1, 3.0) - 0.1).abs() < 1e-12);
        assert!((rear_capped.stance_s_at(0, 4.0) - 0.091).abs() < 1e-12, "the front uncapped at 4 m/s");
        let both = Gait { rear_stance_sweep_max_m: 0.35, ..capped };
        assert!((both.stance_s_at(0, 4.0) - 0.075).abs() < 1e-12 && (both.stance_s_at(1, 4.0) - 0.0875).abs() < 1e-12);
    }

    #[test]
    fn the_gait_speed_follows_at_its_rate_from_where_it_starts() {
        let cfg = PlannerConfig { stance_sweep_max_m: 0.3, gait_speed_rate_mps2: 1.0, ..PlannerConfig::defaults() };
        let mut g = Gait::bounding(&cfg);
        g.follow_speed(3.0, None);
        assert_eq!(g.speed_mps(), 3.0, "a gait starting takes the speed at once");
        // A step to 4 m/s: 1 m/s² over 2 ms ticks.
        for _ in 0..100 {
            g.follow_speed(4.0, Some(0.002));
        }
        assert!((g.speed_mps() - 3.2).abs() < 1e-9, "{}", g.speed_mps());
        // Backwards counts by its size; a non-finite speed changes nothing.
        g.follow_speed(-3.2, None);
        g.follow_speed(f64::NAN, Some(0.002));
        assert_eq!(g.speed_mps(), 3.2);
    }

    #[test]
    fn at_speed_the_period_shortens_to_its_sweep_with_duty_and_flights_in_proportion() {
        let cfg = PlannerConfig { period_sweep_max_m: 0.3, period_min_s: 0.16, ..PlannerConfig::defaults() };
        let mut g = Gait::bounding(&cfg);
        // Not following the speed (a template outside period_templates): the authors' period.
        assert_eq!(g.period_s_at(4.0), 0.26);
        g.set_period_follows_speed(true);
        // Below 0.3 / (0.26 * 0.4) = 2.88 m/s: the authors' period.
        for v in [0.0, 1.0, 2.8, -2.8] {
            assert_eq!(g.period_s_at(v), 0.26, "{v}");
        }
        // Above: the stance sweeps 0.3 m, in 0.4 of a shorter stride, down to period_min_s.
        assert!((g.period_s_at(3.75) - 0.2).abs() < 1e-12, "{}", g.period_s_at(3.75));
        assert!((g.period_s_at(-3.75) - 0.2).abs() < 1e-12, "backwards too");
        assert_eq!(g.period_s_at(6.0), 0.16, "period_min_s");
        assert!((g.stance_s_at(1, 3.75) - 0.08).abs() < 1e-12 && (3.75 * g.stance_s_at(0, 3.75) - 0.3).abs() < 1e-12);
        g.follow_speed(3.75, None);
        let (front, rear, flight, flights) = sampled(&g);
        assert!((front - 0.08).abs() < 1e-4 && (rear - 0.08).abs() < 1e-4, "{front} {rear}");
        assert_eq!(flights, 2, "still a bound with two flights");
        assert!((flight - 2.0 * 0.1 * 0.2).abs() < 1e-4, "two flights of 0.1 of the period each: {flight}");
        assert!((g.swing_s(0) - 0.12).abs() < 1e-12);
        // The longer duty sets it: a rear duty of 0.5 sweeps 0.3 m at 2.3 m/s.
        let rear_long = Gait { rear_duty: 0.5, ..g.clone() };
        assert!((rear_long.period_s_at(3.0) - 0.2).abs() < 1e-12, "{}", rear_long.period_s_at(3.0));
        // Off (period_sweep_max_m 0): the authors' period at any speed.
        let mut authors = Gait::bounding(&PlannerConfig { period_sweep_max_m: 0.0, ..PlannerConfig::defaults() });
        authors.set_period_follows_speed(true);
        assert_eq!(authors.period_s_at(5.0), 0.26);
        // The defaults for a flat motor curve (0.29 m): the authors' period to 2.79 m/s, 0.29 /
        // (4 x 0.4) s at 4.
        let mut gazebo = Gait::bounding(&PlannerConfig::defaults_for_motor(ActuatorModel::Gazebo));
        gazebo.set_period_follows_speed(true);
        assert_eq!(gazebo.period_s_at(2.78), 0.26);
        assert!((gazebo.period_s_at(4.0) - 0.18125).abs() < 1e-12, "{}", gazebo.period_s_at(4.0));
        // For a motor whose torque falls with speed (0.27 m): from 2.60 m/s, 0.27 / (3 x 0.4) s
        // at 3, and the floor of 0.16 s from 4.22.
        let mut linear = Gait::bounding(&PlannerConfig::defaults_for_motor(ActuatorModel::Linear));
        linear.set_period_follows_speed(true);
        assert_eq!(linear.period_s_at(2.59), 0.26);
        assert!((linear.period_s_at(3.0) - 0.27 / 1.2).abs() < 1e-12, "{}", linear.period_s_at(3.0));
        assert_eq!(linear.period_s_at(4.5), 0.16);
    }

    #[test]
    fn a_period_that_changes_moves_every_leg_on_from_where_it_was() {
        let cfg = PlannerConfig { period_sweep_max_m: 0.3, period_min_s: 0.16, ..PlannerConfig::defaults() };
        let mut g = Gait::bounding(&cfg);
        g.set_period_follows_speed(true);
        g.follow_speed(2.0, None);
        g.restart_stride();
        let dt = 0.002;
        let mut last = g.schedule(0.0);
        let (mut touchdowns, mut periods) = (0, vec![]);
        // 2 m/s to 4 m/s at 1 m/s² and on: the period goes 0.26 -> 0.1875 s.
        for k in 1..3000 {
            let t = k as f64 * dt;
            g.follow_speed(2.0 + (t - 0.5).clamp(0.0, 2.0), Some(dt));
            let now = g.schedule(t);
            periods.push(g.period_now_s());
            for (i, (a, b)) in last.iter().zip(&now).enumerate() {
                if a.stance == b.stance {
                    // Progress by the phase rate, never a jump (a period change rescales the
                    // phase within its stance or swing by at most the change of duty: none here).
                    let step = b.phase - a.phase;
                    assert!(step > 0.0 && step < 1.5 * dt * b.rate_hz, "leg {i} at {t}: {a:?} -> {b:?}");
                } else {
                    assert!(
                        a.phase > 0.95 && b.phase < 0.05,
                        "leg {i} changes over at the end only, {t}: {a:?} -> {b:?}"
                    );
                    touchdowns += usize::from(b.stance);
                }
            }
            last = now;
        }
        assert!((periods[0] - 0.26).abs() < 1e-12 && (periods.last().unwrap() - 0.1875).abs() < 1e-9, "{periods:?}");
        // 6 s of bounding: about 6 / 0.26 .. 6 / 0.19 strides, each leg landing once a stride.
        assert!((4 * 23..=4 * 32).contains(&touchdowns), "{touchdowns}");
        // The front pair together, the rear pair together, half a stride apart, throughout.
        assert_eq!(last[0].stance, last[1].stance);
        assert_eq!(last[2].stance, last[3].stance);
    }
}
