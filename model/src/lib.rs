//! The Unitree A1 for bound: one robot description, read from the URDF.
//!
//! `model/a1.urdf` is the single source of the robot's numbers; this crate
//! loads it (or a user's variant) into a [`Robot`] and gives, per leg and in
//! the body (trunk) frame:
//!
//! - forward kinematics of the foot and its 3×3 Jacobian, computed along the
//!   URDF chain (so a variant with other offsets works);
//! - inverse kinematics, closed-form for A1-shaped legs (hip about x, thigh
//!   and calf about y) with the geometry taken from the chain, else numeric,
//!   and in both cases checked against the chain;
//! - whole-body mass properties for a joint configuration: total mass, CoM
//!   and composite inertia about the CoM (the planner's single rigid body).
//!
//! ```
//! use bound_model::{Leg, Robot, STAND_Q_RAD};
//! let a1 = Robot::a1();
//! let foot = a1.foot_position(Leg::FL, STAND_Q_RAD);
//! assert!((foot.z + 0.318).abs() < 1e-3);
//! let q = a1.inverse_kinematics(Leg::FL, &foot).unwrap();
//! assert!((q[1] - STAND_Q_RAD[1]).abs() < 1e-9);
//! ```

mod error;
mod joint_rate_causes;
mod kinematics;
mod leg;
mod mass;
pub mod motor;
mod robot;

pub use error::{IkError, ModelError};
pub use joint_rate_causes::{JointRateCauses, LegMotion};
pub use kinematics::{foot_jacobian_inverse, LegChain, MIN_FOOT_JACOBIAN_DET};
pub use leg::{Leg, JOINTS_PER_LEG, NUM_JOINTS};
pub use mass::MassProperties;
pub use robot::{Collision, Joint, JointKind, Link, Robot, Shape};

/// The bundled A1 description (`model/a1.urdf`).
pub const A1_URDF: &str = include_str!("../a1.urdf");

/// Joint angles of one leg standing, rad (hip, thigh, calf): unitree_guide's
/// stand pose (control.md), feet about 0.318 m below the hips.
pub const STAND_Q_RAD: [f64; 3] = [0.0, 0.67, -1.3];

/// All twelve joints standing, legs FR, FL, RR, RL.
pub fn stand_q_all() -> [f64; NUM_JOINTS] {
    let mut q = [0.0; NUM_JOINTS];
    for leg in Leg::ALL {
        q[leg.index() * JOINTS_PER_LEG..][..JOINTS_PER_LEG].copy_from_slice(&STAND_Q_RAD);
    }
    q
}
