//! The gait schedule: which legs stand and where each is in its phase.

use crate::config::PlannerConfig;

/// A periodic gait.
#[derive(Debug, Clone, PartialEq)]
pub struct Gait {
    pub period_s: f64,
    /// Fraction of the period each leg is in stance.
    pub duty: f64,
    /// Phase offset of each leg, FR, FL, RR, RL.
    pub offsets: [f64; 4],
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
        Gait { period_s: cfg.period_s, duty: cfg.duty, offsets: cfg.offsets }
    }

    pub fn stance_s(&self) -> f64 {
        self.period_s * self.duty
    }

    pub fn swing_s(&self) -> f64 {
        self.period_s * (1.0 - self.duty)
    }

    /// The schedule at time `t_s` since the gait started:
    /// p = ((t + T - T·offset) mod T) / T; stance while p < duty.
    pub fn at(&self, t_s: f64) -> [LegPhase; 4] {
        let t = self.period_s;
        self.offsets.map(|off| {
            let p = (t_s + t - t * off).rem_euclid(t) / t;
            if p < self.duty {
                LegPhase { stance: true, phase: p / self.duty, rate_hz: 1.0 / self.stance_s() }
            } else {
                LegPhase { stance: false, phase: (p - self.duty) / (1.0 - self.duty), rate_hz: 1.0 / self.swing_s() }
            }
        })
    }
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
}
