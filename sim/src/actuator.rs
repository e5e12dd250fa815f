//! The A1's joint servo and motor, as the robot's motor controllers run them.
//!
//! The servo law is the robot's; what the motor can give at a speed is one of
//! the named [`ActuatorModel`]s, each with its source (`bound_model::motor`,
//! shared with the planner).

pub use bound_model::motor::{clamp_torque, driving_limit_nm, torque_range_nm, ActuatorModel};
use bound_types::bound::A1Command;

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
}
