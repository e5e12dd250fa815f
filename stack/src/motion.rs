//! A log's trunk and foot motion, from either of its two sources.
//!
//! A simulated run logs the physics' own state (SIM_TRUTH). A real robot's log has
//! none: what it has is wbc's estimate (STATE_ESTIMATE) and the robot's own
//! readings (A1_STATE). [`MotionSample`] is one instant of either, so `bound report`
//! and the experiment read both alike. From the estimate, each foot in contact
//! (the estimator's contact at [`ESTIMATE_CONTACT`] or more) carries the ground
//! force its motors hold, f = −R J⁻ᵀ τ (the inverse of wbc's τ = −Jᵀ Rᵀ f, with
//! A1_STATE's torque estimates): the leg's own inertia and the motors' friction are
//! in that figure, and a foot in the air carries none.

use bound_model::{foot_jacobian_inverse, Leg, Robot};
use bound_types::bound::{A1State, SimTruth, StateEstimate};
use bound_types::channels;
use lcm_codec::Message;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::collections::VecDeque;

/// Where a log's motion comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MotionSource {
    /// The simulator's state (SIM_TRUTH).
    #[default]
    Truth,
    /// wbc's estimate (STATE_ESTIMATE) with the motors' torques (A1_STATE).
    Estimate,
}

impl MotionSource {
    /// The channel the motion is read from.
    pub fn channel(self) -> &'static str {
        match self {
            MotionSource::Truth => channels::SIM_TRUTH,
            MotionSource::Estimate => channels::STATE_ESTIMATE,
        }
    }

    /// The source whose messages come on `channel`, if any.
    pub fn of_channel(channel: &str) -> Option<MotionSource> {
        [MotionSource::Truth, MotionSource::Estimate].into_iter().find(|s| s.channel() == channel)
    }

    /// "truth" or "estimate", as figures.json and the command line name it.
    pub fn name(self) -> &'static str {
        match self {
            MotionSource::Truth => "truth",
            MotionSource::Estimate => "estimate",
        }
    }
}

/// Which source to read: `None` takes the truth where the log has it, else the estimate.
pub type MotionChoice = Option<MotionSource>;

/// An estimated contact of at least this counts as a foot on the ground.
pub const ESTIMATE_CONTACT: f32 = 0.5;

/// One instant of the trunk's and the feet's motion, world frame.
#[derive(Debug, Clone)]
pub struct MotionSample {
    pub utime: i64,
    /// The A1_STATE tick it belongs to.
    pub tick: i64,
    pub p_world_m: Vector3<f64>,
    /// Height of the ground below the trunk, m (the truth's terrain; an estimate's ground is 0).
    pub ground_z_m: f64,
    /// Body to world.
    pub rotation: UnitQuaternion<f64>,
    pub v_world_mps: Vector3<f64>,
    pub omega_world_radps: Vector3<f64>,
    /// Each foot's position (legs FR, FL, RR, RL), m.
    pub p_foot_world_m: [Vector3<f64>; 4],
    /// The ground's force on each foot, N.
    pub f_foot_world_n: [Vector3<f64>; 4],
    pub contact: [bool; 4],
}

fn vec3(v: &[f32; 3]) -> Vector3<f64> {
    Vector3::new(v[0].into(), v[1].into(), v[2].into())
}

fn rotation(q: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
}

/// The trunk's orientation in a SIM_TRUTH (body to world).
pub fn truth_rotation(t: &SimTruth) -> UnitQuaternion<f64> {
    rotation(t.quat)
}

impl MotionSample {
    pub fn from_truth(t: &SimTruth) -> MotionSample {
        MotionSample {
            utime: t.utime,
            tick: t.tick,
            p_world_m: Vector3::from(t.p_world_m),
            ground_z_m: t.ground_z_m,
            rotation: truth_rotation(t),
            v_world_mps: Vector3::from(t.v_world_mps),
            omega_world_radps: Vector3::from(t.omega_world_radps),
            p_foot_world_m: t.p_foot_world_m.map(|p| vec3(&p)),
            f_foot_world_n: t.f_foot_world_n.map(|f| vec3(&f)),
            contact: t.foot_contact,
        }
    }

    /// The estimate `e`, with the ground forces of the A1_STATE `a` of its tick.
    pub fn from_estimate(robot: &Robot, e: &StateEstimate, a: &A1State) -> MotionSample {
        let rot = rotation(e.quat.map(f64::from));
        let contact = e.contact.map(|c| c >= ESTIMATE_CONTACT);
        let f_foot_world_n = std::array::from_fn(|i| {
            if contact[i] {
                ground_force_world_n(robot, Leg::ALL[i], a, &rot).unwrap_or_else(Vector3::zeros)
            } else {
                Vector3::zeros()
            }
        });
        MotionSample {
            utime: e.utime,
            tick: e.tick,
            p_world_m: vec3(&e.p_world_m),
            ground_z_m: 0.0,
            rotation: rot,
            v_world_mps: vec3(&e.v_world_mps),
            omega_world_radps: vec3(&e.omega_world_radps),
            p_foot_world_m: e.p_foot_world_m.map(|p| vec3(&p)),
            f_foot_world_n,
            contact,
        }
    }
}

/// The ground's force on `leg`'s foot that its joints' torques in `a` hold, world frame, N:
/// f = −R J⁻ᵀ τ; `None` for a leg stretched straight (its Jacobian singular).
pub fn ground_force_world_n(robot: &Robot, leg: Leg, a: &A1State, rot: &UnitQuaternion<f64>) -> Option<Vector3<f64>> {
    let i = leg.index();
    let q = [0, 1, 2].map(|k| f64::from(a.q[3 * i + k]));
    let tau = Vector3::new(a.tau_est[3 * i].into(), a.tau_est[3 * i + 1].into(), a.tau_est[3 * i + 2].into());
    let inverse = foot_jacobian_inverse(&robot.foot_jacobian(leg, q))?;
    Some(rot * -(inverse.transpose() * tau))
}

/// A1_STATEs kept for the estimates that follow them (an estimate names its state's tick;
/// over LCM it can arrive a few states late).
const RECENT_STATES: usize = 32;

/// Turns a log's events into motion samples of both sources.
pub struct MotionReader<'a> {
    robot: &'a Robot,
    recent: VecDeque<A1State>,
    /// STATE_ESTIMATEs whose A1_STATE was not in the log (or came too long before).
    pub unmatched_estimates: usize,
}

impl<'a> MotionReader<'a> {
    pub fn new(robot: &'a Robot) -> MotionReader<'a> {
        MotionReader { robot, recent: VecDeque::with_capacity(RECENT_STATES), unmatched_estimates: 0 }
    }

    /// Remembers an A1_STATE for the estimate of its tick.
    pub fn state(&mut self, a: &A1State) {
        if self.recent.len() == RECENT_STATES {
            self.recent.pop_front();
        }
        self.recent.push_back(a.clone());
    }

    /// The sample of a SIM_TRUTH or STATE_ESTIMATE event; `None` for other channels, for a
    /// message that does not decode, and for an estimate whose A1_STATE is not at hand.
    pub fn sample(&mut self, channel: &str, data: &[u8]) -> Option<(MotionSource, MotionSample)> {
        match channel {
            channels::SIM_TRUTH => {
                SimTruth::decode(data).ok().map(|t| (MotionSource::Truth, MotionSample::from_truth(&t)))
            }
            channels::STATE_ESTIMATE => {
                let e = StateEstimate::decode(data).ok()?;
                let Some(a) = self.recent.iter().rev().find(|a| a.tick == e.tick) else {
                    self.unmatched_estimates += 1;
                    return None;
                };
                Some((MotionSource::Estimate, MotionSample::from_estimate(self.robot, &e, a)))
            }
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn standing_state(robot: &Robot, f_world: &[Vector3<f64>; 4], rot: &UnitQuaternion<f64>) -> A1State {
        let mut a = A1State { tick: 7, ..Default::default() };
        for leg in Leg::ALL {
            let i = leg.index();
            let q = bound_model::STAND_Q_RAD;
            let tau = -(robot.foot_jacobian(leg, q).transpose() * (rot.inverse() * f_world[i]));
            for k in 0..3 {
                a.q[3 * i + k] = q[k] as f32;
                a.tau_est[3 * i + k] = tau[k] as f32;
            }
        }
        a
    }

    #[test]
    fn the_torques_give_back_the_ground_force_that_made_them() {
        let robot = Robot::a1();
        let rot = UnitQuaternion::from_euler_angles(0.05, -0.2, 0.3);
        let f = [
            Vector3::new(10.0, -3.0, 60.0),
            Vector3::new(-5.0, 2.0, 40.0),
            Vector3::new(0.0, 0.0, 30.0),
            Vector3::new(20.0, 1.0, 90.0),
        ];
        let a = standing_state(&robot, &f, &rot);
        for leg in Leg::ALL {
            let back = ground_force_world_n(&robot, leg, &a, &rot).unwrap();
            assert!((back - f[leg.index()]).norm() < 1e-3, "{leg}: {back} from {}", f[leg.index()]);
        }
    }

    #[test]
    fn an_estimate_pairs_with_its_own_tick_and_its_feet_in_the_air_carry_nothing() {
        let robot = Robot::a1();
        let f = [Vector3::new(0.0, 0.0, 50.0); 4];
        let a = standing_state(&robot, &f, &UnitQuaternion::identity());
        let mut reader = MotionReader::new(&robot);
        let e =
            StateEstimate { tick: 7, quat: [1.0, 0.0, 0.0, 0.0], contact: [1.0, 0.9, 0.2, 0.5], ..Default::default() };
        let data = e.encode().unwrap();
        assert!(reader.sample(channels::STATE_ESTIMATE, &data).is_none(), "no A1_STATE of tick 7 yet");
        assert_eq!(reader.unmatched_estimates, 1);
        reader.state(&A1State { tick: 6, ..Default::default() });
        reader.state(&a);
        reader.state(&A1State { tick: 8, ..Default::default() });
        let (source, s) = reader.sample(channels::STATE_ESTIMATE, &data).unwrap();
        assert_eq!(source, MotionSource::Estimate);
        assert_eq!(s.contact, [true, true, false, true]);
        assert!((s.f_foot_world_n[0].z - 50.0).abs() < 1e-3 && (s.f_foot_world_n[3].z - 50.0).abs() < 1e-3);
        assert_eq!(s.f_foot_world_n[2], Vector3::zeros(), "a foot in the air carries no force");
        assert!(reader.sample(channels::STATE_ESTIMATE, b"not a message").is_none());
        assert!(reader.sample(channels::LEG_PLAN, &data).is_none());
    }
}
