//! The A1's joint servo and motor, as the robot's motor controllers run them.
//!
//! The servo law is the robot's; what the motor can give at a speed is one of
//! the named [`ActuatorModel`]s, each with its source.

use bound_types::bound::A1Command;
use serde::Deserialize;

/// What a joint motor can give at a speed (the effort and velocity limits are the URDF's).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum ActuatorModel {
    /// The authors' Gazebo: effort clamped to the limit, and no driving torque while the
    /// joint turns faster than its velocity limit (braking allowed). gazebo-classic's
    /// `Joint::CheckAndTruncateForce` through gazebo_ros_control; ros_control's
    /// `EffortJointSaturationHandle` does the same.
    Gazebo,
    /// A DC motor's straight line: driving torque from the effort limit at rest to zero
    /// at the velocity limit, 33.5 (1 - |dq| / 21) N m for the A1 (Isaac Lab's DCMotor in
    /// `UNITREE_A1_CFG`); braking keeps the full limit. The pessimistic reading.
    Linear,
    /// Effort clamped to the limit at any speed.
    None,
}

/// Joint torque for one joint, N·m, before clamping.
/// Off: none. Damping: `-damping_kd · dq`. Servo: the robot's law
/// `tau_ff + kp (q_des - q) + kd (dq_des - dq)`. A non-finite command gives 0.
pub fn servo_torque(cmd: &A1Command, i: usize, q: f64, dq: f64, damping_kd: f64) -> f64 {
    let tau = match cmd.mode {
        A1Command::MODE_SERVO => {
            f64::from(cmd.tau_ff[i])
                + f64::from(cmd.kp[i]) * (f64::from(cmd.q_des[i]) - q)
                + f64::from(cmd.kd[i]) * (f64::from(cmd.dq_des[i]) - dq)
        }
        A1Command::MODE_DAMPING => -damping_kd * dq,
        _ => 0.0,
    };
    if tau.is_finite() {
        tau
    } else {
        0.0
    }
}

/// The largest driving torque (τ·dq > 0) the motor gives at `dq`, N·m.
pub fn driving_limit_nm(model: ActuatorModel, dq: f64, effort_nm: f64, velocity_radps: f64) -> f64 {
    match model {
        ActuatorModel::None => effort_nm,
        ActuatorModel::Gazebo if dq.abs() > velocity_radps => 0.0,
        ActuatorModel::Gazebo => effort_nm,
        ActuatorModel::Linear => effort_nm * (1.0 - dq.abs() / velocity_radps).max(0.0),
    }
}

/// Clamps a torque to what the motor gives at `dq`: driving torque to
/// [`driving_limit_nm`], braking torque to the effort limit.
pub fn clamp_torque(tau: f64, dq: f64, effort_nm: f64, velocity_radps: f64, model: ActuatorModel) -> f64 {
    let limit = if tau * dq > 0.0 { driving_limit_nm(model, dq, effort_nm, velocity_radps) } else { effort_nm };
    tau.clamp(-limit, limit)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn servo_modes() {
        let mut c = A1Command { mode: A1Command::MODE_SERVO, ..Default::default() };
        c.kp[0] = 10.0;
        c.kd[0] = 1.0;
        c.q_des[0] = 1.0;
        c.tau_ff[0] = 0.5;
        assert_eq!(servo_torque(&c, 0, 0.5, 2.0, 3.0), 0.5 + 5.0 - 2.0);
        c.mode = A1Command::MODE_DAMPING;
        assert_eq!(servo_torque(&c, 0, 0.5, 2.0, 3.0), -6.0);
        c.mode = A1Command::MODE_OFF;
        assert_eq!(servo_torque(&c, 0, 0.5, 2.0, 3.0), 0.0);
        c.mode = A1Command::MODE_SERVO;
        c.tau_ff[0] = f32::NAN;
        assert_eq!(servo_torque(&c, 0, 0.5, 2.0, 3.0), 0.0);
    }

    #[test]
    fn each_actuator_model_limits_as_its_source_says() {
        use ActuatorModel::*;
        // None: the effort limit at any speed.
        assert_eq!(clamp_torque(100.0, 0.0, 33.5, 21.0, None), 33.5);
        assert_eq!(clamp_torque(100.0, 40.0, 33.5, 21.0, None), 33.5);
        // Linear: 33.5 (1 - |dq| / 21) while driving, the full limit while braking.
        assert_eq!(clamp_torque(-100.0, 0.0, 33.5, 21.0, Linear), -33.5);
        assert!((clamp_torque(100.0, 10.5, 33.5, 21.0, Linear) - 16.75).abs() < 1e-12);
        assert!((clamp_torque(-100.0, -10.5, 33.5, 21.0, Linear) + 16.75).abs() < 1e-12);
        assert_eq!(clamp_torque(-100.0, 10.5, 33.5, 21.0, Linear), -33.5, "braking keeps the full limit");
        assert_eq!(clamp_torque(100.0, 25.0, 33.5, 21.0, Linear), 0.0);
        // Gazebo: full torque up to the velocity limit, no driving torque past it, braking allowed.
        assert_eq!(clamp_torque(100.0, 20.9, 33.5, 21.0, Gazebo), 33.5);
        assert_eq!(clamp_torque(100.0, 21.5, 33.5, 21.0, Gazebo), 0.0);
        assert_eq!(clamp_torque(100.0, -21.5, 33.5, 21.0, Gazebo), 33.5, "braking a joint turning backwards");
    }
}
