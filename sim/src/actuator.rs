//! The A1's joint servo, as the robot's motor controllers run it.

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

/// Clamps a torque to the effort limit, optionally derated with speed:
/// driving torque (τ·dq > 0) keeps the full limit up to `knee` × the velocity
/// limit, then falls linearly to zero at the velocity limit; braking torque
/// keeps the full limit. `knee` 0 is a DC motor's line from stall torque to
/// no-load speed; 1 is full torque up to the velocity limit and none beyond.
pub fn clamp_torque(
    tau: f64,
    dq: f64,
    effort_nm: f64,
    velocity_radps: f64,
    torque_speed_limit: bool,
    knee: f64,
) -> f64 {
    let limit = if torque_speed_limit && tau * dq > 0.0 {
        let knee_radps = knee.clamp(0.0, 1.0) * velocity_radps;
        if dq.abs() <= knee_radps {
            effort_nm
        } else if dq.abs() >= velocity_radps {
            0.0
        } else {
            effort_nm * (velocity_radps - dq.abs()) / (velocity_radps - knee_radps)
        }
    } else {
        effort_nm
    };
    tau.clamp(-limit, limit)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn modes_and_clamps() {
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
        assert_eq!(clamp_torque(100.0, 0.0, 33.5, 21.0, false, 0.0), 33.5);
        assert_eq!(clamp_torque(-100.0, 0.0, 33.5, 21.0, true, 0.0), -33.5);
        assert!((clamp_torque(100.0, 10.5, 33.5, 21.0, true, 0.0) - 16.75).abs() < 1e-12);
        assert_eq!(clamp_torque(-100.0, 10.5, 33.5, 21.0, true, 0.0), -33.5, "braking keeps the full limit");
        // With a knee at half the velocity limit: full torque to 10.5 rad/s, half at 15.75.
        assert_eq!(clamp_torque(100.0, 10.5, 33.5, 21.0, true, 0.5), 33.5);
        assert!((clamp_torque(100.0, 15.75, 33.5, 21.0, true, 0.5) - 16.75).abs() < 1e-12);
        // Knee 1: full torque up to the velocity limit, no driving torque past it.
        assert_eq!(clamp_torque(100.0, 20.9, 33.5, 21.0, true, 1.0), 33.5);
        assert_eq!(clamp_torque(100.0, 21.5, 33.5, 21.0, true, 1.0), 0.0);
    }
}
