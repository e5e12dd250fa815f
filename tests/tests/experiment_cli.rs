//! `bound experiment paper`: the three runs, the summary and the figures.

use bound_tests::{bound, exclusive, run_ok};

#[test]
fn the_paper_experiment_writes_its_summary_and_figures() {
    let _machine = exclusive();
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("paper.json");
    let out = run_ok(bound().args(["experiment", "paper", "--out"]).arg(dir.path()).arg("--json").arg(&json));
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("| slip |") && table.contains("~3.6"), "the table beside the paper's numbers:\n{table}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    for t in ["com", "lip", "slip"] {
        let r = &v["templates"][t];
        for key in ["top_speed_mps", "pitch_amp_rad", "pitch_mean_rad", "peak_fz_front_n", "peak_fz_rear_n"] {
            assert!(r[key].as_f64().is_some_and(f64::is_finite), "{t}.{key}: {r}");
        }
        assert!(r.get("fell_at_s").is_some() && r.get("cot").is_some(), "{r}");
        assert!(v["peak_fz_at_common_speed_n"][t].as_f64().is_some(), "{v}");
        // Speed change per stance at 1 m/s: measured when written, every template brakes in
        // front stance and speeds up in rear stance by about 0.3 m/s (the opposite of the
        // paper's account of CoM driving).
        let dv = &v["stance_dv_mps_by_speed"]["1.0"][t];
        let (front, rear) = (dv["front"].as_f64(), dv["rear"].as_f64());
        assert!(front.is_some_and(|f| f < 0.0) && rear.is_some_and(|r| r > 0.0), "{t}: {dv}");
        assert!(dir.path().join(format!("fig4_{t}.png")).is_file());
        assert!(dir.path().join(format!("{t}.lcm")).is_file(), "each run's log, for bound report");
    }
    assert!(v["common_speed_mps"].as_f64().unwrap() > 0.5, "{v}");
    for f in ["summary.json", "summary.md", "fig3_speed.png", "fig5_grf.png"] {
        assert!(dir.path().join(f).is_file(), "{f}");
    }
    // The targets under the paper's conditions (measured when written: SLIP 4.31 m/s
    // tracked at a 4.00 command, LIP 4.21, neither falling; the paper: SLIP ~3.6, LIP 3.0).
    let slip = &v["templates"]["slip"];
    assert!(slip["top_speed_mps"].as_f64().unwrap() >= 3.6, "SLIP: {slip}");
    assert!(slip["top_command_mps"].as_f64().unwrap() >= 4.0 && slip["fell_at_s"].is_null(), "SLIP at 4: {slip}");
    let lip_top = v["templates"]["lip"]["top_speed_mps"].as_f64().unwrap();
    assert!(lip_top >= 3.0, "{v}");
    // CoM driving as the authors ran it stays far below LIP (measured when written: never
    // within 10 % of the command, 1.21 m/s at most; the paper: 0.3 m/s), and at the highest
    // speed all three reach SLIP's peak vertical force is below CoM driving's (measured:
    // 10 ms mean 331 against 389 N).
    let com = &v["templates"]["com"];
    assert!(com["reached_mps"].as_f64().unwrap() < 0.5 * lip_top, "CoM driving: {com}");
    let at_common = &v["peak_fz_at_common_speed_10ms_n"];
    assert!(at_common["slip"].as_f64().unwrap() < at_common["com"].as_f64().unwrap(), "{at_common}");
    assert_eq!(v["settings"]["conditions"], "paper", "{v}");
    // The same plots from a run's log.
    let report = dir.path().join("report");
    run_ok(bound().arg("report").arg(dir.path().join("slip.lcm")).arg("--out").arg(&report));
    assert!(report.join("grf.png").is_file());
}
