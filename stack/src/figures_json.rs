//! The figures of a run as JSON, one shape for `bound experiment`'s summary.json and
//! `bound report`'s figures.json: each front / rear pair of [`Figures`] as two keys.

use crate::evaluation::Figures;
use crate::joint_speed_causes::MeanCauses;
use crate::stance_torque::StanceTorque;
use serde_json::{json, Value};

/// `f` as a JSON object (keys as the README lists them under `bound experiment`).
pub fn figures_json(f: &Figures) -> Value {
    json!({
        "motion": f.motion_source.name(),
        "top_speed_mps": f.top_speed_mps,
        "reached_mps": f.reached_mps,
        "fell_at_s": f.fell_at_s,
        "pitch_amp_rad": f.pitch_amp_rad,
        "pitch_mean_rad": f.pitch_mean_rad,
        "peak_fz_front_n": f.peak_fz_front_n,
        "peak_fz_rear_n": f.peak_fz_rear_n,
        "peak_fz_front_10ms_n": f.peak_fz_front_smoothed_n,
        "peak_fz_rear_10ms_n": f.peak_fz_rear_smoothed_n,
        "top_command_mps": f.top_command_mps,
        "max_joint_speed_radps": f.max_joint_speed_radps,
        "joint_speed_p999_radps": f.joint_speed_p999_radps,
        "joint_speed_p999_swing_radps": f.joint_speed_p999_swing_radps,
        "joint_speed_p999_stance_radps": f.joint_speed_p999_stance_radps,
        "fastest_joint": f.fastest_joint.as_ref().map(|j| json!({
            "joint": j.joint, "leg_in": j.leg_in, "t_s": j.t_s, "speed_radps": j.speed_radps,
        })),
        "joint_speed_over_limit_share": f.over_limit_share,
        "joint_speed_over_limit_at_touchdown_share": f.over_limit_at_touchdown_share,
        "joint_speed_over_limit_causes_radps": f.over_limit_causes.as_ref().map(causes_json),
        "joint_speed_causes_by_speed": f
            .fast_tail_causes_by_speed
            .iter()
            .map(|(v, m)| (format!("{v:.3}"), causes_json(m)))
            .collect::<serde_json::Map<String, Value>>(),
        "stance_thigh_torque_front_nm": f.stance_thigh_torque[0].as_ref().map(stance_torque_json),
        "stance_thigh_torque_rear_nm": f.stance_thigh_torque[1].as_ref().map(stance_torque_json),
        "stance_calf_torque_front_nm": f.stance_calf_torque[0].as_ref().map(stance_torque_json),
        "stance_calf_torque_rear_nm": f.stance_calf_torque[1].as_ref().map(stance_torque_json),
        "cot": f.cot,
        "hip_rmse_front_m": f.hip_rmse_front_m,
        "hip_rmse_rear_m": f.hip_rmse_rear_m,
        "grf_template_rmse_front_n": f.grf_template_rmse_n[0],
        "grf_template_rmse_rear_n": f.grf_template_rmse_n[1],
        "grf_over_template_front": f.grf_over_template[0],
        "grf_over_template_rear": f.grf_over_template[1],
        "touchdown_foot_speed_front_mps": f.touchdown_foot_speed_mps[0],
        "touchdown_foot_speed_rear_mps": f.touchdown_foot_speed_mps[1],
        "stance_loaded_front_s": f.stance_loaded_s[0],
        "stance_loaded_rear_s": f.stance_loaded_s[1],
        "touchdowns_per_stride_front": f.touchdowns_per_stride[0],
        "touchdowns_per_stride_rear": f.touchdowns_per_stride[1],
        "window_s": [f.top_window_s.0, f.top_window_s.1],
        "stance_dv_front_mps": f.stance_dv_mps[0],
        "stance_dv_rear_mps": f.stance_dv_mps[1],
    })
}

/// `{"forward": .., "lateral": .., "vertical": .., "rotation": .., "foot": .., "sum": ..,
/// "measured": .., "samples": n}`, rad/s.
fn causes_json(c: &MeanCauses) -> Value {
    let mut v: serde_json::Map<String, Value> =
        c.by_cause_radps.iter().map(|(k, x)| (k.to_string(), json!(x))).collect();
    v.insert("sum".into(), json!(c.sum_radps()));
    v.insert("measured".into(), json!(c.measured_radps));
    v.insert("samples".into(), json!(c.samples));
    Value::Object(v)
}

/// `{"forward", "lateral", "vertical", "asked", "given", "available", "at_curve_share",
/// "at_effort_share", "driving_share", "speed_radps", "samples"}`, N m (signed along the
/// joint's velocity: positive drives).
fn stance_torque_json(t: &StanceTorque) -> Value {
    json!({
        "forward": t.by_axis_nm[0],
        "lateral": t.by_axis_nm[1],
        "vertical": t.by_axis_nm[2],
        "asked": t.asked_nm,
        "given": t.given_nm,
        "available": t.available_nm,
        "at_curve_share": t.at_curve_share,
        "at_effort_share": t.at_effort_share,
        "driving_share": t.driving_share,
        "speed_radps": t.mean_speed_radps,
        "samples": t.samples,
    })
}
