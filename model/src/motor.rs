//! What the A1's joint motors can give at a speed: the curves the simulator
//! drives its joints with and the planner keeps its forces within (one
//! definition for both; the effort and velocity limits are the URDF's).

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

impl ActuatorModel {
    /// The name config/bound.toml gives it (`[sim] actuator`, `[planner] gait_motor`).
    pub fn name(self) -> &'static str {
        match self {
            ActuatorModel::Gazebo => "gazebo",
            ActuatorModel::Linear => "linear",
            ActuatorModel::None => "none",
        }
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

/// The torques the motor gives at `dq`, N·m, `(lowest, highest)`: the driving side
/// limited by [`driving_limit_nm`], the braking side by the effort limit.
pub fn torque_range_nm(model: ActuatorModel, dq: f64, effort_nm: f64, velocity_radps: f64) -> (f64, f64) {
    let drive = driving_limit_nm(model, dq, effort_nm, velocity_radps);
    if dq > 0.0 {
        (-effort_nm, drive)
    } else if dq < 0.0 {
        (-drive, effort_nm)
    } else {
        (-drive, drive)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_model_is_named_as_the_config_names_it() {
        use serde::de::IntoDeserializer;
        for model in [ActuatorModel::Gazebo, ActuatorModel::Linear, ActuatorModel::None] {
            let de: serde::de::value::StrDeserializer<serde::de::value::Error> = model.name().into_deserializer();
            assert_eq!(ActuatorModel::deserialize(de), Ok(model));
        }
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

    #[test]
    fn the_range_is_what_clamping_lets_through() {
        for model in [ActuatorModel::Gazebo, ActuatorModel::Linear, ActuatorModel::None] {
            for dq in [-25.0, -10.5, -1.0, 0.0, 1.0, 10.5, 25.0] {
                let (lo, hi) = torque_range_nm(model, dq, 33.5, 21.0);
                assert_eq!(clamp_torque(100.0, dq, 33.5, 21.0, model), hi, "{model:?} {dq}");
                assert_eq!(clamp_torque(-100.0, dq, 33.5, 21.0, model), lo, "{model:?} {dq}");
            }
        }
    }
}
