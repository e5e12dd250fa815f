//! `bound experiment robustness`: the suite runs in both engines, writes its table, grid and
//! summary, and guards what bound already passes off its tuned path.

use bound_tests::{bound, exclusive, run_ok};

/// Cells bound passes today in both engines (no fall, speed within 10 %): a regression
/// guard. A mechanism that makes more cells pass adds them here.
const MUST_PASS: [&str; 31] = [
    "step 0 -> 2 m/s",
    "step 2 -> 0 m/s",
    "step 0 -> 3 m/s",
    "step 3 -> 0 m/s",
    "reversal 1 -> -1 m/s",
    "turn 0.5 rad/s at 1 m/s",
    "turn 1 rad/s at 1 m/s",
    "turn 0.5 rad/s at 2 m/s",
    "turn 1 rad/s at 2 m/s",
    "turn 0.5 rad/s at 3 m/s",
    "rough 2 cm at 2 m/s",
    "step 3 cm up and down at 2 m/s",
    "payload 5 kg at x +0 m, 2 m/s",
    "payload 3 kg at x +0.1 m, 2 m/s",
    "friction 0.4 at 2 m/s",
    "friction 0.6 at 2 m/s",
    "friction 1 at 2 m/s",
    "motor gazebo, planned for linear, 2 m/s",
    "motor linear, planned for gazebo, 2 m/s",
    "motor torque x1.2, 2 m/s",
    "A1 conditions at 2 m/s",
    "step 3 cm down and up at 3 m/s",
    "payload 3 kg at x +0.1 m, 3 m/s",
    "friction 0.6 at 3 m/s",
    "friction 1 at 3 m/s",
    "motor gazebo, planned for linear, 3 m/s",
    "motor linear, planned for gazebo, 3 m/s",
    "motor torque x1.2, 3 m/s",
    "A1 conditions at 3 m/s",
    "push 20 N s forward at 3 m/s",
    "push 20 N s sideways at 3 m/s",
];

#[test]
fn the_suite_keeps_what_bound_passes_and_reports_every_cell() {
    let _machine = exclusive();
    let dir = tempfile::tempdir().unwrap();
    let out = run_ok(bound().args(["experiment", "robustness", "--engine", "both", "--out"]).arg(dir.path()));
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("| cell | draw | bullet | mujoco |"), "the engines side by side:\n{table}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap()).unwrap();
    let cells = summary["cells"].as_array().unwrap();
    assert_eq!(summary["total"].as_u64().unwrap() as usize, cells.len());
    let passed = cells.iter().filter(|c| c["passed"] == true).count();
    assert_eq!(summary["passed"].as_u64().unwrap() as usize, passed);
    for c in cells {
        let fell = c["fell"].as_bool().unwrap();
        assert_eq!(fell, c["fell_at_s"].as_f64().is_some(), "{c}");
        assert!(c["joint_speed_p999_radps"].as_f64().is_some_and(|v| v >= 0.0), "{c}");
        assert_eq!(c["passed"].as_bool().unwrap(), !fell && holds(c), "pass means held: {c}");
    }
    for name in MUST_PASS {
        for engine in ["bullet", "mujoco"] {
            let c = cells.iter().find(|c| c["name"] == name && c["engine"] == engine);
            let c = c.unwrap_or_else(|| panic!("{name} in {engine} did not run"));
            assert!(c["passed"].as_bool().unwrap(), "regression: {name} in {engine} no longer passes: {c}");
        }
    }
    assert!(dir.path().join("grid.png").is_file());
    let md = std::fs::read_to_string(dir.path().join("summary.md")).unwrap();
    assert!(md.contains("| turn 1 rad/s at 2 m/s | 0 |"), "one row a cell:\n{md}");
}

/// The summary's own rule: no fall and the speed within 10 % or 0.1 m/s.
fn holds(c: &serde_json::Value) -> bool {
    let (cmd, v) = (c["cmd_speed_mps"].as_f64().unwrap(), c["speed_mps"].as_f64().unwrap_or(f64::NAN));
    (v - cmd).abs() <= (0.1 * cmd.abs()).max(0.1)
}

#[test]
fn an_unknown_group_says_which_there_are() {
    let out = bound().args(["experiment", "robustness", "--groups", "stairs"]).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("'stairs' is not a group") && err.contains("rough"), "{err}");
}
