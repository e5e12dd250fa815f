//! Getting up from damping (`[wbc.get_up]`): what a robot that has sat or fallen down
//! needs before the stand-up's joint interpolation is safe.
//!
//! A robot damped in the middle of a bound lands anyhow: nose down, its front legs swept
//! back under the trunk, still sliding or rocking. Interpolating the joints from there
//! straight to the stand pose pushes along legs that point backwards, and the robot
//! stands on its nose or flips (measured: the restarted wbc of
//! `tests/tests/process_faults.rs`, 1 in 8 runs). So a get-up
//! 1. refuses while the trunk lies tilted past `max_tilt_rad` (on its side or back: the
//!    legs cannot right it; the operator has to), and waits while it turns;
//! 2. with every foot within `fold_offset_m` of under its hip, stands up at once (as
//!    before: `stand_up_s`), so a standing robot that was damped is caught at once;
//! 3. else waits until the robot has been at rest for `rest_s` (the IMU's rate and the
//!    joint speeds under their bounds), folds the legs to `fold_q_rad` (feet under the
//!    hips) at `fold_rate_radps`, and then stands up.

use bound_model::{Leg, Robot, NUM_JOINTS};
use bound_types::bound::A1State;
use serde::Deserialize;

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GetUpConfig {
    /// At rest: the IMU's angular rate below this, rad/s.
    pub rest_gyro_radps: f64,
    /// At rest: every joint slower than this, rad/s.
    pub rest_dq_radps: f64,
    /// At rest for this long before getting up, s.
    pub rest_s: f64,
    /// The trunk tilted further than this from upright (body z against world z): no get-up, rad.
    pub max_tilt_rad: f64,
    /// A foot further than this (forward or back, body frame) from under its hip: fold first, m.
    pub fold_offset_m: f64,
    /// The folded leg (hip, thigh, calf), rad.
    pub fold_q_rad: [f64; 3],
    /// The fold's speed: the joint with the furthest to go moves at this mean rate, rad/s.
    pub fold_rate_radps: f64,
}

impl GetUpConfig {
    /// What is wrong with it, if anything.
    pub fn check(&self) -> Result<(), String> {
        let positive =
            [self.rest_gyro_radps, self.rest_dq_radps, self.max_tilt_rad, self.fold_offset_m, self.fold_rate_radps];
        if !(positive.iter().all(|x| x.is_finite() && *x > 0.0) && self.rest_s.is_finite() && self.rest_s >= 0.0) {
            return Err("rest_gyro_radps, rest_dq_radps, max_tilt_rad, fold_offset_m and fold_rate_radps must be > 0, rest_s >= 0".into());
        }
        if self.fold_q_rad.iter().any(|q| !q.is_finite()) {
            return Err("fold_q_rad must be finite".into());
        }
        Ok(())
    }

    /// The fold pose of all four legs.
    pub fn fold_q_all(&self) -> [f64; NUM_JOINTS] {
        std::array::from_fn(|i| self.fold_q_rad[i % 3])
    }

    /// How long folding from `q` takes, s.
    pub fn fold_duration_s(&self, q: &[f64; NUM_JOINTS]) -> f64 {
        let fold = self.fold_q_all();
        let furthest = (0..NUM_JOINTS).map(|i| (fold[i] - q[i]).abs()).fold(0.0, f64::max);
        furthest / self.fold_rate_radps
    }

    /// Whether the legs at `q` must fold before standing up: a foot too far from under its hip.
    pub fn needs_fold(&self, robot: &Robot, q: &[f64; NUM_JOINTS]) -> bool {
        Leg::ALL.iter().any(|&leg| {
            let i = leg.index() * 3;
            let foot = robot.foot_position(leg, [q[i], q[i + 1], q[i + 2]]);
            (foot.x - robot.leg(leg).hip_position().x).abs() > self.fold_offset_m
        })
    }
}

/// The trunk's tilt from upright, rad: the angle between the body's z axis and the world's.
pub fn tilt_rad(quat_wxyz: &[f32; 4]) -> f64 {
    let [w, x, y, z] = quat_wxyz.map(f64::from);
    let norm2 = w * w + x * x + y * y + z * z;
    // R_zz of the (normalised) rotation: cos(tilt).
    let r_zz = 1.0 - 2.0 * (x * x + y * y) / norm2.max(f64::MIN_POSITIVE);
    r_zz.clamp(-1.0, 1.0).acos()
}

/// The IMU's angular rate, rad/s (the norm of `A1State.gyro`).
fn gyro_radps(s: &A1State) -> f64 {
    s.gyro.iter().map(|g| f64::from(*g).powi(2)).sum::<f64>().sqrt()
}

/// Why a get-up asked for now waits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Hold {
    /// The trunk or the legs still move.
    Moving,
    /// The trunk lies tilted this far, rad.
    Tilted(f64),
}

impl std::fmt::Display for Hold {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Hold::Moving => write!(f, "waiting for the robot to come to rest before standing up"),
            Hold::Tilted(t) => write!(f, "tilted {t:.2} rad, will not stand up: set the robot on its feet"),
        }
    }
}

/// Since when the robot has been at rest, by the states' clock.
#[derive(Debug, Clone, Default)]
pub struct RestWatch {
    since_utime: Option<i64>,
    last_utime: Option<i64>,
}

impl RestWatch {
    /// Takes in one state.
    pub fn observe(&mut self, cfg: &GetUpConfig, s: &A1State) {
        let still = gyro_radps(s) < cfg.rest_gyro_radps && s.dq.iter().all(|d| f64::from(d.abs()) < cfg.rest_dq_radps);
        // A state from before the last (a new source) starts the watch again.
        let back = self.last_utime.is_some_and(|t| s.utime < t);
        self.last_utime = Some(s.utime);
        if !still || back {
            self.since_utime = None;
        }
        if still {
            self.since_utime.get_or_insert(s.utime);
        }
    }

    /// Whether the robot has been at rest for `rest_s` at `utime`.
    pub fn at_rest(&self, cfg: &GetUpConfig, utime: i64) -> bool {
        self.since_utime.is_some_and(|t| (utime - t) as f64 * 1e-6 >= cfg.rest_s)
    }

    /// Forgets the past (a new state source).
    pub fn reset(&mut self) {
        *self = RestWatch::default();
    }
}

/// What a get-up asked for at state `s` (joints `q`) does now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Start {
    /// Waits, in damping.
    Wait(Hold),
    /// Folds the legs, then stands up.
    Fold,
    /// Stands up from where the legs are.
    StandUp,
}

/// The get-up's decision: never on its side or back, never while the trunk turns; legs
/// under the hips stand up at once (a standing robot that was damped is caught before it
/// sits down); legs that need folding fold once the robot has been at rest for `rest_s`.
pub fn start(cfg: &GetUpConfig, robot: &Robot, rest: &RestWatch, s: &A1State, q: &[f64; NUM_JOINTS]) -> Start {
    let tilt = tilt_rad(&s.quat);
    if tilt > cfg.max_tilt_rad {
        Start::Wait(Hold::Tilted(tilt))
    } else if gyro_radps(s) >= cfg.rest_gyro_radps {
        Start::Wait(Hold::Moving)
    } else if !cfg.needs_fold(robot, q) {
        Start::StandUp
    } else if rest.at_rest(cfg, s.utime) {
        Start::Fold
    } else {
        Start::Wait(Hold::Moving)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> GetUpConfig {
        crate::WbcConfig::defaults().get_up
    }

    fn still(utime: i64) -> A1State {
        A1State { utime, quat: [1.0, 0.0, 0.0, 0.0], ..Default::default() }
    }

    #[test]
    fn tilt_is_the_angle_from_upright() {
        assert!(tilt_rad(&[1.0, 0.0, 0.0, 0.0]).abs() < 1e-9);
        // 0.5 rad about y (pitch), then about x (roll): both tilt by 0.5.
        let (c, s) = ((0.25f32).cos(), (0.25f32).sin());
        assert!((tilt_rad(&[c, 0.0, s, 0.0]) - 0.5).abs() < 1e-6);
        assert!((tilt_rad(&[c, s, 0.0, 0.0]) - 0.5).abs() < 1e-6);
        // A yaw does not tilt; upside down is pi; an unnormalised quaternion reads the same.
        assert!(tilt_rad(&[c, 0.0, 0.0, s]).abs() < 1e-3);
        assert!((tilt_rad(&[0.0, 1.0, 0.0, 0.0]) - std::f64::consts::PI).abs() < 1e-6);
        assert!((tilt_rad(&[2.0 * c, 0.0, 2.0 * s, 0.0]) - 0.5).abs() < 1e-6);
    }

    #[test]
    fn rest_needs_rest_s_of_still_states_and_any_motion_restarts_it() {
        let c = cfg();
        let mut w = RestWatch::default();
        let rest_us = (c.rest_s * 1e6) as i64;
        for t in (0..rest_us).step_by(1000) {
            w.observe(&c, &still(t));
            assert!(!w.at_rest(&c, t), "still for only {t} us");
        }
        w.observe(&c, &still(rest_us));
        assert!(w.at_rest(&c, rest_us));
        // A joint moving, or the trunk turning, starts the wait again.
        let mut moving = still(rest_us + 1000);
        moving.dq[7] = (2.0 * c.rest_dq_radps) as f32;
        w.observe(&c, &moving);
        assert!(!w.at_rest(&c, rest_us + 1000));
        let mut turning = still(rest_us + 2000);
        turning.gyro[1] = (2.0 * c.rest_gyro_radps) as f32;
        w.observe(&c, &turning);
        w.observe(&c, &still(2 * rest_us + 2000));
        assert!(!w.at_rest(&c, 2 * rest_us + 2000), "the clock starts at the first still state after the motion");
        w.observe(&c, &still(3 * rest_us + 1000));
        assert!(!w.at_rest(&c, 3 * rest_us + 1000), "1 ms short of rest_s");
        w.observe(&c, &still(3 * rest_us + 2000));
        assert!(w.at_rest(&c, 3 * rest_us + 2000));
    }

    #[test]
    fn a_robot_on_its_side_is_not_stood_up_even_at_rest() {
        let c = cfg();
        let mut w = RestWatch::default();
        let (h, s) = ((1.5f32 / 2.0).cos(), (1.5f32 / 2.0).sin());
        let on_side = |t| A1State { utime: t, quat: [h, s, 0.0, 0.0], ..Default::default() };
        for t in (0..2_000_000).step_by(1000) {
            w.observe(&c, &on_side(t));
        }
        let stand = bound_model::stand_q_all();
        match start(&c, &Robot::a1(), &w, &on_side(2_000_000), &stand) {
            Start::Wait(Hold::Tilted(t)) => assert!((t - 1.5).abs() < 1e-3, "{t}"),
            other => panic!("{other:?}"),
        }
        assert!(Hold::Tilted(1.5).to_string().contains("set the robot on its feet"));
    }

    #[test]
    fn legs_under_the_hips_stand_up_at_once_swept_ones_fold_once_at_rest_and_none_while_turning() {
        let (c, robot) = (cfg(), Robot::a1());
        let stand = bound_model::stand_q_all();
        let mut swept = stand;
        swept[1] = 2.18;
        swept[2] = -2.25;
        let mut w = RestWatch::default();
        w.observe(&c, &still(0));
        assert_eq!(start(&c, &robot, &w, &still(0), &stand), Start::StandUp, "no wait for rest");
        assert_eq!(start(&c, &robot, &w, &still(0), &swept), Start::Wait(Hold::Moving));
        let rest_us = (c.rest_s * 1e6) as i64;
        w.observe(&c, &still(rest_us));
        assert_eq!(start(&c, &robot, &w, &still(rest_us), &swept), Start::Fold);
        let mut turning = still(rest_us);
        turning.gyro[0] = (1.5 * c.rest_gyro_radps) as f32;
        assert_eq!(start(&c, &robot, &w, &turning, &stand), Start::Wait(Hold::Moving), "turning: no stand-up");
        assert!(Hold::Moving.to_string().contains("come to rest"));
    }

    #[test]
    fn the_folded_and_the_stand_pose_have_the_feet_under_the_hips_a_swept_leg_does_not() {
        let (c, robot) = (cfg(), Robot::a1());
        assert!(!c.needs_fold(&robot, &c.fold_q_all()));
        assert!(!c.needs_fold(&robot, &bound_model::stand_q_all()));
        // The front legs swept back under the trunk, as a damped bound lands them.
        let mut swept = bound_model::stand_q_all();
        for i in [1, 4] {
            swept[i] = 2.18;
            swept[i + 1] = -2.25;
        }
        assert!(c.needs_fold(&robot, &swept));
        // Folding from the stand pose takes the thigh's and calf's way at fold_rate_radps.
        let stand = bound_model::stand_q_all();
        let furthest = (0..NUM_JOINTS).map(|i| (c.fold_q_all()[i] - stand[i]).abs()).fold(0.0, f64::max);
        assert!((c.fold_duration_s(&stand) - furthest / c.fold_rate_radps).abs() < 1e-12);
        assert_eq!(c.fold_duration_s(&c.fold_q_all()), 0.0);
    }

    #[test]
    fn the_fold_stays_inside_the_urdf_limits_and_the_drivers_position_protection() {
        let (c, robot) = (cfg(), Robot::a1());
        let margin: f64 = bound_config::Config::defaults().key("driver", "position_margin_rad").unwrap();
        for leg in Leg::ALL {
            for (j, (lower, upper)) in robot.leg_limits(leg).into_iter().enumerate() {
                let q = c.fold_q_rad[j];
                assert!(q > lower + margin && q < upper - margin, "{leg:?} joint {j}: {q} in [{lower}, {upper}]");
            }
        }
    }
}
