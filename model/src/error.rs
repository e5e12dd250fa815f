//! What can go wrong loading a robot or solving a leg.

use crate::Leg;
use thiserror::Error;

/// A URDF that cannot serve as the stack's robot.
#[derive(Debug, Error)]
pub enum ModelError {
    #[error("cannot read {path}: {cause}")]
    Io { path: String, cause: std::io::Error },
    #[error("the URDF is malformed: {0}")]
    Urdf(String),
    #[error("the URDF has no {what} named '{name}'{hint}")]
    Missing { what: &'static str, name: String, hint: &'static str },
    #[error("joint '{joint}' connects link '{link}', which the URDF does not define")]
    DanglingJoint { joint: String, link: String },
    #[error("the URDF's links do not form one tree: {0}")]
    NotATree(String),
    #[error("leg {leg}: {why}")]
    BadLeg { leg: Leg, why: String },
}

/// Why a foot target has no joint solution.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum IkError {
    #[error("leg {leg}: target {target_body_m:?} m (body frame) is out of reach: {why}")]
    Unreachable { leg: Leg, target_body_m: [f64; 3], why: String },
    #[error("leg {leg}: reaching {target_body_m:?} m needs {joint} = {value_rad:.4} rad, outside its limits [{lower_rad:.4}, {upper_rad:.4}]")]
    JointLimit { leg: Leg, target_body_m: [f64; 3], joint: String, value_rad: f64, lower_rad: f64, upper_rad: f64 },
}
