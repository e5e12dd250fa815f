//! `bound model` as a user runs it.

use bound_tests::{bound, run_ok};
use serde_json::Value;

fn json_of(args: &[&str]) -> Value {
    serde_json::from_slice(&run_ok(bound().args(args)).stdout).unwrap()
}

#[test]
fn model_json_has_the_standing_model() {
    let v = json_of(&["model", "--json"]);
    assert!((v["total_mass_kg"].as_f64().unwrap() - 12.776).abs() < 1e-9);
    assert_eq!(v["com_m"].as_array().unwrap().len(), 3);
    let i = v["inertia_com_kgm2"].as_array().unwrap();
    assert_eq!(i.len(), 3);
    assert_eq!(i[0][1], i[1][0], "symmetric");
    assert_eq!(v["stand_q"].as_array().unwrap().len(), 12);
    let feet = v["stand_feet_body_m"].as_array().unwrap();
    assert_eq!(feet.len(), 4);
    assert!((feet[1][1].as_f64().unwrap() - 0.1308).abs() < 1e-9, "FL foot y");
}

#[test]
fn model_json_writes_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("model.json");
    run_ok(bound().args(["model", "--json"]).arg(&file));
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    assert!(v["total_mass_kg"].is_number());
}

#[test]
fn fk_takes_negative_angles() {
    let v = json_of(&["model", "fk", "--leg", "FR", "--q", "0.1", "0.8", "-1.6", "--json"]);
    let p: Vec<f64> = v["foot_body_m"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    // Independent closed form: x = 0.1805 - 0.2 sin(0.8) - 0.2 sin(-0.8)
    assert!((p[0] - 0.1805).abs() < 1e-9, "{p:?}");
    let z_leg = -0.2 * 0.8f64.cos() - 0.2 * (-0.8f64).cos();
    let (s, c) = 0.1f64.sin_cos();
    assert!((p[1] - (-0.047 - 0.0838 * c - z_leg * s)).abs() < 1e-9, "{p:?}");
    assert!((p[2] - (-0.0838 * s + z_leg * c)).abs() < 1e-9, "{p:?}");
}

#[test]
fn ik_round_trips_fk_and_reports_unreachable_targets() {
    let fk = json_of(&["model", "fk", "--leg", "RL", "--q", "-0.2", "0.9", "-1.7", "--json"]);
    let p: Vec<String> = fk["foot_body_m"].as_array().unwrap().iter().map(|x| x.to_string()).collect();
    let ik = json_of(&["model", "ik", "--leg", "RL", "--p", &p[0], &p[1], &p[2], "--json"]);
    let q: Vec<f64> = ik["q_rad"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    for (a, b) in q.iter().zip([-0.2, 0.9, -1.7]) {
        assert!((a - b).abs() < 1e-7, "{q:?}");
    }
    let out = bound().args(["model", "ik", "--leg", "FR", "--p", "0.2", "-0.13", "-0.7"]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("out of reach"));
}

#[test]
fn bad_arguments_say_what_to_use() {
    let out = bound().args(["model", "fk", "--leg", "XX", "--q", "0", "0", "0"]).output().unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("use FR, FL, RR or RL"));
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.urdf");
    std::fs::write(&bad, "<robot name='r'><link name='trunk'/></robot>").unwrap();
    let out = bound().args(["model", "--urdf"]).arg(&bad).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no joint named 'FR_hip_joint'"), "{err}");
}

#[test]
fn stance_prints_the_slowest_ideal_stance_per_speed_and_stance_time() {
    let v = json_of(&["model", "stance", "--speed", "2", "4", "--stance-s", "0.075", "0.104", "--json"]);
    assert_eq!(v["velocity_limit_radps"].as_f64(), Some(21.0), "the URDF's limit");
    let rows = v["stances"].as_array().unwrap();
    assert_eq!(rows.len(), 4, "two speeds by two stance times");
    let peak = |i: usize| rows[i]["peak_joint_speed_radps"].as_f64().unwrap();
    for (i, row) in rows.iter().enumerate() {
        let (speed, stance) = (row["speed_mps"].as_f64().unwrap(), row["stance_s"].as_f64().unwrap());
        assert!((row["sweep_m"].as_f64().unwrap() - speed * stance).abs() < 1e-12);
        // No stance turns the leg slower than the speed over the tallest hip height tried.
        assert!(peak(i) >= speed / 0.36, "{row}");
        let h = row["hip_height_m"].as_f64().unwrap();
        assert!((0.2..=0.36 + 1e-9).contains(&h), "{row}");
    }
    // Faster, and a longer stance at the same speed, turn the joints faster.
    assert!(peak(2) > peak(0) && peak(3) > peak(1), "{rows:?}");
    assert!(peak(1) > peak(0) && peak(3) > peak(2), "{rows:?}");
    let out = bound().args(["model", "stance", "--stance-s", "0"]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("a stance time must be > 0 s"));
}

#[test]
fn hip_rise_prints_the_front_rise_and_the_share_the_joints_allow() {
    // The defaults' gait (the linear motor, the authors' swing apex).
    let v = json_of(&["model", "hip-rise", "--speed", "3", "4", "--json"]);
    assert_eq!(v["gait_motor"], "linear");
    assert_eq!(v["template"], "slip");
    let rows = v["speeds"].as_array().unwrap();
    let front = |k: usize, key: &str| rows[k]["front"][key].as_f64().unwrap();
    // At 3 m/s the whole rise (the authors' nose-up mean lifts the front hips about 2 cm); at
    // 4 m/s, where a steady swing passes 21 rad/s already, none of it.
    assert!(front(0, "whole_rise_m") > 0.015 && front(0, "share") == 1.0, "{rows:?}");
    assert!(front(1, "whole_rise_m") > 0.015 && front(1, "share") == 0.0 && front(1, "rise_m") == 0.0, "{rows:?}");
    assert_eq!(rows[0]["rear"]["rise_m"].as_f64(), Some(0.0), "the rear pair is not raised by default");
    // A config that turns it off says so.
    let dir = tempfile::tempdir().unwrap();
    let off = dir.path().join("off.toml");
    std::fs::write(&off, "[planner]\nhip_height_with_pitch = \"off\"\n").unwrap();
    let v = json_of(&["model", "hip-rise", "--speed", "3", "--json", "--config", off.to_str().unwrap()]);
    assert_eq!(v["speeds"][0]["front"]["rise_m"].as_f64(), Some(0.0));
    // For the Gazebo curve SLIP swings lower (slip_swing_height_m 0.06), and a steady swing
    // stays within the limit with all of the rise at 4 m/s.
    let gazebo = json_of(&["model", "hip-rise", "--speed", "4", "--motor", "gazebo", "--json"]);
    assert_eq!(
        (gazebo["gait_motor"].as_str(), gazebo["speeds"][0]["front"]["share"].as_f64()),
        (Some("gazebo"), Some(1.0))
    );
}

#[test]
fn gait_prints_the_period_the_planner_runs_at_each_speed() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("period.toml");
    std::fs::write(&cfg, "[planner]\nperiod_sweep_max_m = 0.3\n").unwrap();
    let cfg = cfg.to_str().unwrap();
    let v = json_of(&["model", "gait", "--speed", "2", "3.75", "--config", cfg, "--json"]);
    assert_eq!(v["template"], "slip");
    let rows = v["speeds"].as_array().unwrap();
    let at = |i: usize, k: &str| rows[i][k].as_f64().unwrap();
    // 2 m/s sweeps 0.208 m at the authors' 0.26 s; 3.75 m/s would sweep 0.39: 0.3 / (3.75 * 0.4).
    assert!((at(0, "period_s") - 0.26).abs() < 1e-12 && (at(1, "period_s") - 0.2).abs() < 1e-12, "{rows:?}");
    let rear = |i: usize, k: &str| rows[i][k]["rear"].as_f64().unwrap();
    assert!((rear(1, "stance_s") - 0.08).abs() < 1e-12 && (rear(1, "sweep_m") - 0.3).abs() < 1e-12);
    assert!((rear(1, "swing_s") - 0.12).abs() < 1e-12);
    let flights: Vec<f64> = rows[1]["flights_s"].as_array().unwrap().iter().map(|f| f.as_f64().unwrap()).collect();
    assert!(flights.iter().all(|f| (f - 0.02).abs() < 1e-12), "two flights of 0.1 of the stride: {flights:?}");
    // The shorter stance turns the rear joints slower than the authors' at the same speed would.
    let ideal = |v: &Value| v["speeds"][1]["rear_ideal_stance_radps"].as_f64().unwrap();
    let com = json_of(&["model", "gait", "--template", "com", "--speed", "2", "3.75", "--config", cfg, "--json"]);
    assert!((com["speeds"][1]["period_s"].as_f64().unwrap() - 0.26).abs() < 1e-12, "CoM driving keeps its period");
    assert!(ideal(&v) < ideal(&com) - 1.0, "{} against {}", ideal(&v), ideal(&com));
    // For a flat motor curve (period_sweep_max_m 0.29): SLIP strides at 0.29 / (4 x 0.4) s at
    // 4 m/s.
    let gazebo = json_of(&["model", "gait", "--speed", "2", "4", "--motor", "gazebo", "--json"]);
    assert_eq!(gazebo["speeds"][0]["period_s"].as_f64(), Some(0.26));
    assert!((gazebo["speeds"][1]["period_s"].as_f64().unwrap() - 0.18125).abs() < 1e-12, "{gazebo}");
    // The defaults plan for [sim] actuator, "linear", whose torque falls with speed
    // ([planner.falling_torque] period_sweep_max_m 0.27): the authors' stride at 2 m/s,
    // 0.27 / (4 x 0.4) s at 4.
    let defaults = json_of(&["model", "gait", "--speed", "2", "4", "--json"]);
    assert_eq!(defaults["gait_motor"], "linear");
    assert_eq!(defaults["speeds"][0]["period_s"].as_f64(), Some(0.26));
    assert!((defaults["speeds"][1]["period_s"].as_f64().unwrap() - 0.16875).abs() < 1e-12, "{defaults}");
}
