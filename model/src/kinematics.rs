//! Leg kinematics in the body (trunk) frame, along the URDF chain.
//!
//! A leg is `S0 · R(a0, q0) · S1 · R(a1, q1) · S2 · R(a2, q2) · T`: fixed
//! segments `S` (joint origins with any fixed joints folded in), joint
//! rotations about their axes, and the fixed tail `T` to the foot. Forward
//! kinematics and the Jacobian use exactly that product. Inverse kinematics
//! is closed-form when the chain has the A1's shape (hip about ±x, thigh and
//! calf about ±y, offsets only along the obvious axes), with lengths read
//! from the chain; otherwise it is solved numerically. Either way the answer
//! is checked against forward kinematics.

use crate::{IkError, JointKind, Leg, ModelError, Robot};
use nalgebra::{Isometry3, Matrix3, Unit, UnitQuaternion, Vector3};

/// Distance below which a solution reproduces its target, m.
const IK_TOLERANCE_M: f64 = 1e-7;
/// Slack allowed on joint limits for round-off, rad.
const LIMIT_SLACK_RAD: f64 = 1e-9;
/// Offsets this small count as zero when checking the A1 shape, m.
const SHAPE_EPS: f64 = 1e-12;
const NUMERIC_IK_ITERATIONS: usize = 100;

/// Below this |det J| a leg's foot Jacobian is taken as singular (the leg stretched), m³.
pub const MIN_FOOT_JACOBIAN_DET: f64 = 1e-5;

/// The inverse of a foot Jacobian (body frame), or `None` near a singular leg
/// (|det J| at most [`MIN_FOOT_JACOBIAN_DET`]): foot velocities to joint rates.
pub fn foot_jacobian_inverse(jac: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    if jac.determinant().abs() > MIN_FOOT_JACOBIAN_DET {
        jac.try_inverse()
    } else {
        None
    }
}

/// The chain of one leg, from the body frame to the foot.
#[derive(Debug, Clone)]
pub struct LegChain {
    pub leg: Leg,
    /// Joint indices: hip, thigh, calf.
    pub joints: [usize; 3],
    /// The foot link.
    pub foot: usize,
    segments: [Isometry3<f64>; 3],
    axes: [Unit<Vector3<f64>>; 3],
    tail: Isometry3<f64>,
    shape: Option<A1Shape>,
}

/// The closed-form parameters of an A1-shaped leg.
#[derive(Debug, Clone, Copy)]
struct A1Shape {
    /// Hip joint position in the body frame.
    hip_m: Vector3<f64>,
    /// Lateral offset from the hip axis to the thigh joint (signed, + left).
    abduction_m: f64,
    thigh_m: f64,
    calf_m: f64,
    /// +1 or -1: the hip axis is ±x, the thigh and calf axes ±y.
    axis_sign: [f64; 3],
}

fn rotation(axis: &Unit<Vector3<f64>>, q: f64) -> Isometry3<f64> {
    Isometry3::from_parts(Default::default(), UnitQuaternion::from_axis_angle(axis, q))
}

/// Up to four joint-angle solutions of one foot target (two hip branches, two knees),
/// kept on the stack: inverse kinematics runs in the 1 kHz step.
#[derive(Debug, Clone, Copy, Default)]
struct Candidates {
    q: [[f64; 3]; 4],
    n: usize,
}

impl Candidates {
    fn push(&mut self, q: [f64; 3]) {
        self.q[self.n] = q;
        self.n += 1;
    }

    fn as_slice(&self) -> &[[f64; 3]] {
        &self.q[..self.n]
    }
}

impl LegChain {
    /// Finds a leg's chain by the names `{leg}_hip_joint`, `{leg}_thigh_joint`,
    /// `{leg}_calf_joint` and the link `{leg}_foot`.
    pub(crate) fn find(robot: &Robot, leg: Leg) -> Result<LegChain, ModelError> {
        const HINT: &str =
            " (legs are found by the names {leg}_hip_joint, {leg}_thigh_joint, {leg}_calf_joint and {leg}_foot)";
        let bad = |why: String| ModelError::BadLeg { leg, why };
        let mut joints = [0; 3];
        for (j, slot) in joints.iter_mut().enumerate() {
            let name = leg.joint_name(j);
            *slot = robot.joint_index(&name).ok_or(ModelError::Missing { what: "joint", name, hint: HINT })?;
            let joint = &robot.joints[*slot];
            if !matches!(joint.kind, JointKind::Revolute | JointKind::Continuous) {
                return Err(bad(format!("joint '{}' must be revolute, not {:?}", joint.name, joint.kind)));
            }
        }
        let foot_name = leg.foot_link();
        let foot =
            robot.link_index(&foot_name).ok_or(ModelError::Missing { what: "link", name: foot_name, hint: HINT })?;
        let [hip, thigh, calf] = joints.map(|j| &robot.joints[j]);
        let seg = |from: usize, joint: &crate::Joint| {
            robot.fixed_transform(from, joint.parent).map(|t| t * joint.origin).map_err(&bad)
        };
        let segments = [seg(robot.root, hip)?, seg(hip.child, thigh)?, seg(thigh.child, calf)?];
        let tail = robot.fixed_transform(calf.child, foot).map_err(&bad)?;
        let axes = [hip.axis, thigh.axis, calf.axis];
        let mut chain = LegChain { leg, joints, foot, segments, axes, tail, shape: None };
        chain.shape = chain.a1_shape();
        Ok(chain)
    }

    /// The closed-form parameters, if the chain has the A1's shape.
    fn a1_shape(&self) -> Option<A1Shape> {
        let [s0, s1, s2] = &self.segments;
        let no_rotation = |t: &Isometry3<f64>| t.rotation.angle() < SHAPE_EPS;
        if !(no_rotation(s0) && no_rotation(s1) && no_rotation(s2) && no_rotation(&self.tail)) {
            return None;
        }
        let sign = |a: &Unit<Vector3<f64>>, e: Vector3<f64>| {
            let d = a.dot(&e);
            ((d.abs() - 1.0).abs() < SHAPE_EPS).then_some(d.signum())
        };
        let axis_sign = [
            sign(&self.axes[0], Vector3::x())?,
            sign(&self.axes[1], Vector3::y())?,
            sign(&self.axes[2], Vector3::y())?,
        ];
        let (t1, t2, t3) = (s1.translation.vector, s2.translation.vector, self.tail.translation.vector);
        let only = |v: Vector3<f64>, keep: usize| (0..3).all(|i| i == keep || v[i].abs() < SHAPE_EPS);
        if !(only(t1, 1) && only(t2, 2) && only(t3, 2)) || t2.z >= 0.0 || t3.z >= 0.0 {
            return None;
        }
        Some(A1Shape { hip_m: s0.translation.vector, abduction_m: t1.y, thigh_m: -t2.z, calf_m: -t3.z, axis_sign })
    }

    /// True when inverse kinematics is closed-form for this leg.
    pub fn has_closed_form_ik(&self) -> bool {
        self.shape.is_some()
    }

    /// Frames before each joint's rotation, and the foot frame, in the body frame.
    fn frames(&self, q: [f64; 3]) -> ([Isometry3<f64>; 3], Isometry3<f64>) {
        let f0 = self.segments[0];
        let f1 = f0 * rotation(&self.axes[0], q[0]) * self.segments[1];
        let f2 = f1 * rotation(&self.axes[1], q[1]) * self.segments[2];
        let foot = f2 * rotation(&self.axes[2], q[2]) * self.tail;
        ([f0, f1, f2], foot)
    }

    /// Foot position in the body frame, m.
    pub fn foot_position(&self, q: [f64; 3]) -> Vector3<f64> {
        self.frames(q).1.translation.vector
    }

    /// The leg drawn as a chain, body frame, m: the hip (abduction) joint, the thigh
    /// joint, the knee (calf joint) and the foot.
    pub fn joint_points(&self, q: [f64; 3]) -> [Vector3<f64>; 4] {
        let ([f0, f1, f2], foot) = self.frames(q);
        [f0.translation.vector, f1.translation.vector, f2.translation.vector, foot.translation.vector]
    }

    /// The hip joint's position in the body frame, m.
    pub fn hip_position(&self) -> Vector3<f64> {
        self.segments[0].translation.vector
    }

    /// d(foot position, body frame)/dq, 3×3, columns hip, thigh, calf.
    pub fn foot_jacobian(&self, q: [f64; 3]) -> Matrix3<f64> {
        let (frames, foot) = self.frames(q);
        let p = foot.translation.vector;
        let mut jac = Matrix3::zeros();
        for i in 0..3 {
            let axis = frames[i].rotation * self.axes[i].into_inner();
            jac.set_column(i, &axis.cross(&(p - frames[i].translation.vector)));
        }
        jac
    }

    fn within_limits(&self, robot: &Robot, q: [f64; 3]) -> Result<(), (usize, f64)> {
        for (i, &ji) in self.joints.iter().enumerate() {
            let j = &robot.joints[ji];
            if q[i] < j.lower_rad - LIMIT_SLACK_RAD || q[i] > j.upper_rad + LIMIT_SLACK_RAD {
                return Err((i, q[i]));
            }
        }
        Ok(())
    }

    /// Shifts each angle by a whole turn where that brings it within its limits.
    fn within_range(&self, robot: &Robot, mut q: [f64; 3]) -> [f64; 3] {
        use std::f64::consts::TAU;
        for (i, &ji) in self.joints.iter().enumerate() {
            let j = &robot.joints[ji];
            let inside = |x: f64| x >= j.lower_rad - LIMIT_SLACK_RAD && x <= j.upper_rad + LIMIT_SLACK_RAD;
            let turns = (q[i] / TAU).round();
            if let Some(x) = [q[i], q[i] - turns * TAU, q[i] - (turns - 1.0) * TAU, q[i] - (turns + 1.0) * TAU]
                .into_iter()
                .find(|&x| inside(x))
            {
                q[i] = x;
            }
        }
        q
    }

    /// Closed-form candidates: (knee back, foot below) first, then the others.
    fn closed_form(&self, s: &A1Shape, target: &Vector3<f64>) -> Result<Candidates, String> {
        let p = target - s.hip_m;
        let r2 = p.y * p.y + p.z * p.z;
        let d = s.abduction_m;
        if r2 < d * d {
            return Err(format!(
                "it is {:.4} m from the hip axis, closer than the {:.4} m abduction offset",
                r2.sqrt(),
                d.abs()
            ));
        }
        let (l1, l2) = (s.thigh_m, s.calf_m);
        let mut out = Candidates::default();
        for z_sign in [-1.0, 1.0] {
            let zp = z_sign * (r2 - d * d).sqrt();
            let q0 = p.z.atan2(p.y) - zp.atan2(d);
            let xp = p.x;
            let cos_knee = (xp * xp + zp * zp - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
            if cos_knee.abs() > 1.0 + 1e-12 {
                let reach = (xp * xp + zp * zp).sqrt();
                return Err(format!(
                    "it is {reach:.4} m from the thigh joint, outside the {:.4}..{:.4} m the leg spans",
                    (l1 - l2).abs(),
                    l1 + l2
                ));
            }
            for knee_sign in [-1.0, 1.0] {
                let q2 = knee_sign * cos_knee.clamp(-1.0, 1.0).acos();
                let (a, b) = (l1 + l2 * q2.cos(), l2 * q2.sin());
                let q1 = (-xp).atan2(-zp) - b.atan2(a);
                out.push([q0 * s.axis_sign[0], q1 * s.axis_sign[1], q2 * s.axis_sign[2]]);
            }
        }
        Ok(out)
    }

    /// Damped least squares from the middle of the joint ranges.
    fn numeric(&self, robot: &Robot, target: &Vector3<f64>) -> [f64; 3] {
        let mut q = self.joints.map(|j| {
            let (lo, hi) = (robot.joints[j].lower_rad, robot.joints[j].upper_rad);
            if lo.is_finite() && hi.is_finite() {
                0.5 * (lo + hi)
            } else {
                0.0
            }
        });
        for _ in 0..NUMERIC_IK_ITERATIONS {
            let e = target - self.foot_position(q);
            if e.norm() < IK_TOLERANCE_M * 1e-3 {
                break;
            }
            let j = self.foot_jacobian(q);
            let damping = 1e-6;
            let step = (j.transpose() * j + Matrix3::identity() * damping).try_inverse().map(|m| m * j.transpose() * e);
            let Some(dq) = step else { break };
            for i in 0..3 {
                q[i] += dq[i];
            }
        }
        q
    }

    /// Joint angles that put the foot at `target_body_m`, within the limits.
    pub fn inverse_kinematics(&self, robot: &Robot, target_body_m: &Vector3<f64>) -> Result<[f64; 3], IkError> {
        let target = [target_body_m.x, target_body_m.y, target_body_m.z];
        let unreachable = |why: String| IkError::Unreachable { leg: self.leg, target_body_m: target, why };
        let candidates = match &self.shape {
            Some(s) => self.closed_form(s, target_body_m).map_err(unreachable)?,
            None => {
                let mut one = Candidates::default();
                one.push(self.numeric(robot, target_body_m));
                one
            }
        };
        let reaches = |q: &&[f64; 3]| (self.foot_position(**q) - target_body_m).norm() < IK_TOLERANCE_M;
        let mut first_violation = None;
        for q in candidates.as_slice().iter().filter(reaches).map(|q| self.within_range(robot, *q)) {
            match self.within_limits(robot, q) {
                Ok(()) => return Ok(q),
                Err(v) => {
                    first_violation.get_or_insert(v);
                }
            }
        }
        let Some((i, value_rad)) = first_violation else {
            return Err(unreachable("no joint angles reproduce it".into()));
        };
        let j = &robot.joints[self.joints[i]];
        Err(IkError::JointLimit {
            leg: self.leg,
            target_body_m: target,
            joint: j.name.clone(),
            value_rad,
            lower_rad: j.lower_rad,
            upper_rad: j.upper_rad,
        })
    }
}

impl Robot {
    /// Foot position of `leg` in the body frame, m.
    pub fn foot_position(&self, leg: Leg, q: [f64; 3]) -> Vector3<f64> {
        self.leg(leg).foot_position(q)
    }

    /// Foot Jacobian of `leg` in the body frame.
    pub fn foot_jacobian(&self, leg: Leg, q: [f64; 3]) -> Matrix3<f64> {
        self.leg(leg).foot_jacobian(q)
    }

    /// Joint angles of `leg` for a foot target in the body frame.
    pub fn inverse_kinematics(&self, leg: Leg, target_body_m: &Vector3<f64>) -> Result<[f64; 3], IkError> {
        self.leg(leg).inverse_kinematics(self, target_body_m)
    }
}
