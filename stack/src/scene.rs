//! What `bound view` draws: the robot at one instant, from the bus's messages.
//!
//! A [`SceneBuilder`] takes messages as they come (live from the bus, or from a
//! log) and makes a [`Scene`]: the trunk's box and each leg's chain in world
//! coordinates, through the model's kinematics, twice — from SIM_TRUTH's pose
//! (with A1_STATE's joint angles) and from the estimate's — with each foot's
//! contact and ground force, and the speeds and pitch the page plots. The
//! page only projects and draws; all the robotics is here.

use crate::ground_profile::GroundProfile;
use bound_bus::log::LogReader;
use bound_model::{Leg, Robot};
use bound_types::bound::{A1State, LegPlan, SimTruth, StateEstimate, UserCommand};
use bound_types::channels;
use lcm_codec::Message;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::Serialize;
use std::path::Path;

/// A point in the world frame, m.
pub type Point = [f32; 3];

/// The robot drawn from one pose.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Body {
    /// The trunk's collision box: its 8 corners, world frame (bottom 4 then top 4).
    pub trunk: [Point; 8],
    /// Per leg (FR, FL, RR, RL): hip joint, thigh joint, knee, foot centre.
    pub legs: [[Point; 4]; 4],
    pub pitch_rad: f32,
    pub yaw_rad: f32,
    /// Forward speed in the world frame, m/s.
    pub vx_mps: f32,
}

/// One instant.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Scene {
    /// Time of the state drawn (the source's clock), s.
    pub t_s: f64,
    /// From SIM_TRUTH (a simulated source only).
    pub truth: Option<Body>,
    /// From STATE_ESTIMATE: what the controller believes. With a truth, drawn at the
    /// truth's horizontal position (the estimate's x, y have an origin of their own and
    /// drift); its height, orientation and joint angles are its own.
    pub estimate: Option<Body>,
    /// Per foot: in contact (the truth's, else the estimate's).
    pub contact: [bool; 4],
    /// Per foot: the ground's force on it, N (the truth's; else the plan's stance forces).
    pub grf_n: [Point; 4],
    /// The operator's forward speed, m/s, and mode (`damping`, `stand`, `bound`).
    pub vx_cmd_mps: f32,
    pub mode: &'static str,
    /// The ground seen around the trunk, (x, z) in x order, m
    /// ([`crate::ground_profile`]); empty while every ground seen is flat.
    pub ground: Vec<[f32; 2]>,
}

/// The newest of each message, made into scenes.
pub struct SceneBuilder {
    robot: Robot,
    /// Box half-extents, m.
    half_box_m: Vector3<f64>,
    state: Option<A1State>,
    truth: Option<SimTruth>,
    estimate: Option<StateEstimate>,
    plan: Option<LegPlan>,
    user: Option<UserCommand>,
    ground: GroundProfile,
}

/// How far to either side of the trunk a scene carries the ground, m (more than the view
/// shows at its widest).
const GROUND_SPAN_M: f64 = 3.0;

/// The A1's trunk box (URDF) for a model without one, m.
const FALLBACK_TRUNK_M: [f64; 3] = [0.267, 0.194, 0.114];

/// The trunk as drawn (the view, gait.gif): the URDF's collision box (length, width,
/// height), or the A1's for a model without one, m.
pub fn trunk_size_m(robot: &Robot) -> Vector3<f64> {
    robot.trunk_box_m().unwrap_or(Vector3::from(FALLBACK_TRUNK_M))
}
/// An estimate's contact at least this counts as a foot on the ground.
const CONTACT_AT: f32 = 0.5;

impl SceneBuilder {
    pub fn new(robot: Robot) -> SceneBuilder {
        let size = trunk_size_m(&robot);
        SceneBuilder {
            robot,
            half_box_m: size / 2.0,
            state: None,
            truth: None,
            estimate: None,
            plan: None,
            user: None,
            ground: GroundProfile::default(),
        }
    }

    /// Takes one message of `channel` (others are ignored); false if it did not decode.
    pub fn take(&mut self, channel: &str, data: &[u8]) -> bool {
        fn put<T: Message>(slot: &mut Option<T>, data: &[u8]) -> bool {
            T::decode(data).map(|m| *slot = Some(m)).is_ok()
        }
        match channel {
            channels::A1_STATE => put(&mut self.state, data),
            channels::SIM_TRUTH => {
                let ok = put(&mut self.truth, data);
                if let (true, Some(t)) = (ok, &self.truth) {
                    self.ground.add_truth(t);
                }
                ok
            }
            channels::STATE_ESTIMATE => put(&mut self.estimate, data),
            channels::LEG_PLAN => put(&mut self.plan, data),
            channels::USER_COMMAND => put(&mut self.user, data),
            _ => true,
        }
    }

    /// The scene now, once a state or an estimate has come.
    pub fn scene(&self) -> Option<Scene> {
        let q = self
            .state
            .as_ref()
            .map(|s| s.q.map(f64::from))
            .or_else(|| self.estimate.as_ref().map(|e| e.q.map(f64::from)))?;
        let truth = self.truth.as_ref().map(|t| {
            let [w, x, y, z] = t.quat;
            self.body(&Vector3::from(t.p_world_m), &unit(w, x, y, z), &q, t.v_world_mps[0])
        });
        let estimate = self.estimate.as_ref().map(|e| {
            let [w, x, y, z] = e.quat.map(f64::from);
            let mut p = Vector3::from(e.p_world_m.map(f64::from));
            if let Some(t) = &self.truth {
                // The estimate's horizontal origin is its own (the start pose) and drifts:
                // drawn over the truth, so what differs is its height and orientation.
                (p.x, p.y) = (t.p_world_m[0], t.p_world_m[1]);
            }
            self.body(&p, &unit(w, x, y, z), &e.q.map(f64::from), f64::from(e.v_world_mps[0]))
        });
        let (contact, grf_n) = match (&self.truth, &self.plan) {
            (Some(t), _) => (t.foot_contact, t.f_foot_world_n),
            (None, Some(p)) => (p.stance, p.f_world_n),
            (None, None) => {
                (self.estimate.as_ref().map_or([false; 4], |e| e.contact.map(|c| c >= CONTACT_AT)), [[0.0; 3]; 4])
            }
        };
        let t_utime = self.truth.as_ref().map(|t| t.utime).or(self.state.as_ref().map(|s| s.utime));
        let t_utime = t_utime.or(self.estimate.as_ref().map(|e| e.utime)).unwrap_or(0);
        let (vx_cmd_mps, mode) = self.user.as_ref().map_or((0.0, "damping"), |u| (u.vx_mps, mode_name(u.mode)));
        let centre_x = truth.as_ref().or(estimate.as_ref()).map_or(0.0, |b| f64::from(b.legs[0][0][0]));
        let ground = if self.ground.is_flat() {
            Vec::new()
        } else {
            self.ground.between(centre_x - GROUND_SPAN_M, centre_x + GROUND_SPAN_M)
        };
        Some(Scene { t_s: t_utime as f64 * 1e-6, truth, estimate, contact, grf_n, vx_cmd_mps, mode, ground })
    }

    fn body(&self, p: &Vector3<f64>, rot: &UnitQuaternion<f64>, q: &[f64; 12], vx_mps: f64) -> Body {
        let world = |b: Vector3<f64>| -> Point {
            let w = p + rot * b;
            [w.x as f32, w.y as f32, w.z as f32]
        };
        let h = self.half_box_m;
        let trunk = std::array::from_fn(|k| {
            let sx = if k & 1 == 0 { -1.0 } else { 1.0 };
            let sy = if k & 2 == 0 { -1.0 } else { 1.0 };
            let sz = if k < 4 { -1.0 } else { 1.0 };
            world(Vector3::new(sx * h.x, sy * h.y, sz * h.z))
        });
        let legs = Leg::ALL.map(|leg| {
            let i = leg.index() * 3;
            self.robot.leg(leg).joint_points([q[i], q[i + 1], q[i + 2]]).map(world)
        });
        let (_, pitch, yaw) = rot.euler_angles();
        Body { trunk, legs, pitch_rad: pitch as f32, yaw_rad: yaw as f32, vx_mps: vx_mps as f32 }
    }
}

fn unit(w: f64, x: f64, y: f64, z: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
}

fn mode_name(mode: i8) -> &'static str {
    match mode {
        UserCommand::MODE_STAND => "stand",
        UserCommand::MODE_BOUND => "bound",
        _ => "damping",
    }
}

/// What a log held for the view.
#[derive(Debug, Clone, Default)]
pub struct LogScenes {
    pub scenes: Vec<Scene>,
    /// Messages of the drawn channels that did not decode (dropped, counted).
    pub undecodable: u64,
}

/// The scenes of a log, one per `every_s` of the source's time (a state's tick time).
pub fn scenes_from_log(log: &Path, robot: Robot, every_s: f64) -> std::io::Result<LogScenes> {
    let mut builder = SceneBuilder::new(robot);
    let mut out = LogScenes::default();
    let mut last_t = f64::NEG_INFINITY;
    for ev in LogReader::open(log)? {
        let ev = ev.map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e.to_string()))?;
        if !builder.take(&ev.channel, &ev.data) {
            out.undecodable += 1;
            continue;
        }
        // A scene per period, made when its truth (or, without a sim, its estimate) is in.
        let paces = if builder.truth.is_some() { channels::SIM_TRUTH } else { channels::STATE_ESTIMATE };
        if ev.channel != paces {
            continue;
        }
        if let Some(s) = builder.scene() {
            if s.t_s - last_t >= every_s - 1e-9 {
                last_t = s.t_s;
                out.scenes.push(s);
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_truth_scene_stands_on_its_feet_where_the_sim_says() {
        let robot = Robot::a1();
        let stand_h = robot.stand_hip_height_m();
        let mut b = SceneBuilder::new(robot);
        assert!(b.scene().is_none(), "nothing to draw yet");
        let q = bound_model::stand_q_all().map(|q| q as f32);
        let state = A1State { utime: 2_000_000, q, ..Default::default() };
        let truth = SimTruth {
            utime: 2_000_000,
            p_world_m: [1.0, 0.0, stand_h],
            quat: [1.0, 0.0, 0.0, 0.0],
            foot_contact: [true; 4],
            f_foot_world_n: [[0.0, 0.0, 30.0]; 4],
            ..Default::default()
        };
        assert!(b.take(channels::A1_STATE, &state.encode().unwrap()));
        assert!(b.take(channels::SIM_TRUTH, &truth.encode().unwrap()));
        assert!(!b.take(channels::SIM_TRUTH, b"not a message"), "a bad message is refused");
        let s = b.scene().unwrap();
        assert_eq!(s.t_s, 2.0);
        let body = s.truth.unwrap();
        for leg in body.legs {
            let foot = leg[3];
            // The foot centre sits one foot radius above the ground (about 0.02 m).
            assert!(foot[2] > 0.0 && foot[2] < 0.03, "foot at {foot:?}");
            assert!(leg[0][2] > 0.3, "hip high: {:?}", leg[0]);
        }
        let (xs, zs): (Vec<f32>, Vec<f32>) = body.trunk.iter().map(|c| (c[0], c[2])).unzip();
        let span = |v: &[f32]| v.iter().cloned().fold(f32::MIN, f32::max) - v.iter().cloned().fold(f32::MAX, f32::min);
        assert!((span(&xs) - 0.267).abs() < 1e-3 && (span(&zs) - 0.114).abs() < 1e-3, "the URDF's box");
        assert_eq!(s.contact, [true; 4]);
        assert!(s.estimate.is_none());
    }

    #[test]
    fn the_scene_carries_the_ground_the_sim_has_reported_and_none_while_it_is_flat() {
        let mut b = SceneBuilder::new(Robot::a1());
        let state = A1State { q: bound_model::stand_q_all().map(|q| q as f32), ..Default::default() };
        assert!(b.take(channels::A1_STATE, &state.encode().unwrap()));
        let at = |x: f64, ground_z_m: f64| SimTruth {
            p_world_m: [x, 0.0, 0.3],
            quat: [1.0, 0.0, 0.0, 0.0],
            ground_z_m,
            ..Default::default()
        };
        assert!(b.take(channels::SIM_TRUTH, &at(0.0, 0.0).encode().unwrap()));
        assert!(b.scene().unwrap().ground.is_empty(), "flat: the page draws its own line");
        assert!(b.take(channels::SIM_TRUTH, &at(0.5, 0.05).encode().unwrap()));
        let g = b.scene().unwrap().ground;
        let heights: Vec<f32> = g.iter().map(|p| p[1]).collect();
        assert_eq!(heights, vec![0.0, 0.0, 0.05, 0.05], "the step under the trunk, carried to the ends: {g:?}");
    }
}
