//! `bound experiment paper`: the three runs, the summary and the figures.

use bound_tests::{bound, exclusive, run_ok};

#[test]
fn the_paper_experiment_writes_its_summary_and_figures_in_both_engines() {
    let _machine = exclusive();
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("paper.json");
    let out = run_ok(
        bound().args(["experiment", "paper", "--engine", "both", "--out"]).arg(dir.path()).arg("--json").arg(&json),
    );
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("| slip | mujoco |") && table.contains("~3.6"), "the engines side by side:\n{table}");
    let both: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    for f in ["summary.json", "summary.md"] {
        assert!(dir.path().join(f).is_file(), "{f}");
    }
    for engine in ["bullet", "mujoco"] {
        let v = &both["engines"][engine];
        let edir = dir.path().join(engine);
        for t in ["com", "lip", "slip"] {
            let r = &v["templates"][t];
            for key in ["top_speed_mps", "pitch_amp_rad", "pitch_mean_rad", "peak_fz_front_n", "peak_fz_rear_n"] {
                assert!(r[key].as_f64().is_some_and(f64::is_finite), "{engine} {t}.{key}: {r}");
            }
            assert!(r.get("fell_at_s").is_some() && r.get("cot").is_some(), "{r}");
            assert!(r["joint_speed_p999_radps"].as_f64().unwrap() <= r["max_joint_speed_radps"].as_f64().unwrap());
            assert!(r["leg_contact_steps"].as_u64().is_some(), "legs collide under the paper's conditions: {r}");
            // How often the fastest joint passed the URDF's 21 rad/s, and the share of that
            // at touchdowns: a share, and none to give when nothing passed it.
            let over = r["joint_speed_over_limit_share"].as_f64().unwrap();
            let at_touchdown = r["joint_speed_over_limit_at_touchdown_share"].as_f64();
            assert!((0.0..=1.0).contains(&over), "{engine} {t}: {r}");
            assert_eq!(at_touchdown.is_some(), over > 0.0, "{engine} {t}: {r}");
            assert!(at_touchdown.is_none_or(|s| (0.0..=1.0).contains(&s)), "{engine} {t}: {r}");
            // What turned the joints past it, by cause: given when something passed it, and
            // the kinematic split explains the measured speed (measured when written: within
            // 0.5 % past the limit and 2 % in every speed bin; SIM_TRUTH's feet lagging their
            // joints by a step put bins up to 53 % off).
            let causes = &r["joint_speed_over_limit_causes_radps"];
            if over > 0.0 {
                let (sum, measured) = (causes["sum"].as_f64().unwrap(), causes["measured"].as_f64().unwrap());
                assert!(causes["samples"].as_u64().unwrap() > 0 && measured > 21.0, "{engine} {t}: {causes}");
                assert!((sum - measured).abs() <= 0.05 * measured, "{engine} {t}: {causes}");
            } else {
                assert!(causes.is_null(), "{engine} {t}: {causes}");
            }
            // What the plan's forces ask of the stance thighs and calves, split by the force's
            // axes, against what the motor gives at their speed: within the URDF's 33.5 N m.
            for (pair, joint) in [("front", "thigh"), ("rear", "thigh"), ("front", "calf"), ("rear", "calf")] {
                let th = &r[format!("stance_{joint}_torque_{pair}_nm")];
                let parts: f64 = ["forward", "lateral", "vertical"].iter().map(|k| th[k].as_f64().unwrap()).sum();
                assert!((parts - th["asked"].as_f64().unwrap()).abs() < 1e-9, "{engine} {t} {pair} {joint}: {th}");
                let available = th["available"].as_f64().unwrap();
                assert!(th["samples"].as_u64().unwrap() > 0 && (0.0..=33.5).contains(&available), "{th}");
                let share = |k: &str| th[k].as_f64().unwrap();
                for k in ["at_curve_share", "at_effort_share", "driving_share"] {
                    assert!((0.0..=1.0).contains(&share(k)), "{k}: {th}");
                }
                // Driving at the curve and braking at the effort are apart.
                assert!(share("at_curve_share") <= share("driving_share") + 1e-12, "{th}");
                assert!(share("at_effort_share") <= 1.0 - share("driving_share") + 1e-12, "{th}");
            }
            // ... and of each speed's fastest moments (fig8): every bin explained the same way.
            let by_speed = r["joint_speed_causes_by_speed"].as_object().unwrap();
            assert!(!by_speed.is_empty(), "{engine} {t}: {r}");
            for (v, c) in by_speed {
                let (sum, measured) = (c["sum"].as_f64().unwrap(), c["measured"].as_f64().unwrap());
                assert!(
                    v.parse::<f64>().is_ok() && (sum - measured).abs() <= 0.05 * measured.max(1.0),
                    "{engine} {t} {v}: {c}"
                );
            }
            // Touchdowns (issue 15): the feet's speed over the ground as they land and the load
            // each pair carries per stride, within a stride (0.26 s) and more than a bounce (the
            // issue measured stances breaking into 5-16 ms bounces). Measured at 4 m/s: SLIP's
            // rear pairs 28 / 26 ms of their 72 ms stance (setting 12; 32 / 31 before it).
            for pair in ["front", "rear"] {
                let td = r[format!("touchdown_foot_speed_{pair}_mps")].as_f64().unwrap();
                let loaded = r[format!("stance_loaded_{pair}_s")].as_f64().unwrap();
                assert!(td.is_finite() && td >= 0.0 && (0.02..0.26).contains(&loaded), "{engine} {t} {pair}: {r}");
                // Every foot lands in every stride (at least once: bounces and chatter add).
                let landings = r[format!("touchdowns_per_stride_{pair}")].as_f64().unwrap();
                assert!(landings >= 0.9, "{engine} {t} {pair}: {landings} landings per foot and stride");
            }
            assert!(v["peak_fz_at_common_speed_n"][t].as_f64().is_some(), "{v}");
            // Speed change per stance at 1 m/s: measured when written, in both engines every
            // template brakes in front stance and speeds up in rear stance by 0.28-0.43 m/s
            // (the opposite of the paper's account of CoM driving).
            let dv = &v["stance_dv_mps_by_speed"]["1.0"][t];
            let (front, rear) = (dv["front"].as_f64(), dv["rear"].as_f64());
            assert!(front.is_some_and(|f| f < 0.0) && rear.is_some_and(|r| r > 0.0), "{engine} {t}: {dv}");
            assert!(edir.join(format!("fig4_{t}.png")).is_file());
            assert!(edir.join(format!("{t}.lcm")).is_file(), "each run's log, for bound report");
        }
        assert!(v["common_speed_mps"].as_f64().unwrap() > 0.5, "{v}");
        for f in ["summary.json", "summary.md", "fig3_speed.png", "fig5_grf.png"] {
            assert!(edir.join(f).is_file(), "{engine}: {f}");
        }
        assert_eq!(v["settings"]["conditions"], "paper", "{v}");
        assert_eq!(v["settings"]["engine"], engine, "{v}");
        assert_eq!(v["settings"]["actuator"], "gazebo", "the authors' actuator: {v}");
        // Under the authors' actuator, foot friction and colliding legs (measured when written:
        // SLIP 4.14 m/s tracked in Bullet, falling at 86 s, 3.25 in MuJoCo, falling at 55 s; LIP
        // 4.00 and 3.77; the paper: SLIP ~3.6, LIP 3.0), both templates pass the paper's LIP.
        let lip_top = v["templates"]["lip"]["top_speed_mps"].as_f64().unwrap();
        let slip_top = v["templates"]["slip"]["top_speed_mps"].as_f64().unwrap();
        assert!(lip_top >= 3.0 && slip_top >= 3.0, "{engine}: LIP {lip_top}, SLIP {slip_top}");
        // Issue 15's "every run": the fastest joint's 99.9th percentile within the URDF's 21
        // rad/s, LIP held there by its speed governor (measured, 6 draws, Bullet / MuJoCo:
        // SLIP 20.31-20.49 / 19.28-19.48, LIP 18.94 / 18.78-20.36, CoM driving 10.68 / 10.70).
        for t in ["com", "lip", "slip"] {
            let p999 = v["templates"][t]["joint_speed_p999_radps"].as_f64().unwrap();
            assert!(p999 <= 21.0, "{engine} {t}: p99.9 {p999} rad/s");
        }
        // CoM driving as the authors ran it stays far below LIP: the speed it tracks (the
        // paper's measure, as for LIP and SLIP) at most half LIP's (measured: it never tracks
        // within 10 % of the command; the paper: 0.3 m/s against 3.0), and the highest it
        // touches well under LIP's tracked speed (measured: 1.63 m/s in both engines against
        // LIP's 3.2, governed). At the highest speed all three reach SLIP's peak vertical force
        // is below CoM driving's (measured, 10 ms mean, 6 draws: 341-342 against 401 N in Bullet,
        // 342-345 against 399 N in MuJoCo).
        let com = &v["templates"]["com"];
        assert!(com["top_speed_mps"].as_f64().unwrap() <= 0.5 * lip_top, "{engine} CoM driving: {com}");
        assert!(com["reached_mps"].as_f64().unwrap() < 0.6 * lip_top, "{engine} CoM driving: {com}");
        let at_common = &v["peak_fz_at_common_speed_10ms_n"];
        assert!(at_common["slip"].as_f64().unwrap() < at_common["com"].as_f64().unwrap(), "{engine}: {at_common}");
    }
    let dir_bullet = dir.path().join("bullet");
    // The same plots from a run's log, and the same figures as the experiment's summary
    // (read back from the log, the fall by the one definition of a fall).
    let report = dir.path().join("report");
    let paper_toml = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/experiment/paper.toml");
    let out = run_ok(
        bound().arg("report").arg(dir_bullet.join("slip.lcm")).arg("--out").arg(&report).args(["--config", paper_toml]),
    );
    assert!(report.join("grf.png").is_file());
    let figures: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("figures.json")).unwrap()).unwrap();
    let mut summary = both["engines"]["bullet"]["templates"]["slip"].clone();
    summary.as_object_mut().unwrap().remove("leg_contact_steps");
    assert_eq!(figures, summary, "bound report's figures are the experiment's");
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(said.contains("top tracked") && said.contains("p99.9"), "{said}");
    assert!(said.contains("rear thighs in stance: asked"), "{said}");
    assert!(said.contains("rear calves in stance: asked"), "{said}");
}

/// The A1 conditions: the linear motor curve, rotor inertia, joint friction, latency and
/// sensor noise are what the runs are made with.
#[test]
fn the_a1_conditions_run_and_say_so() {
    let _machine = exclusive();
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("a1.json");
    run_ok(
        bound()
            .args(["experiment", "paper", "--conditions", "a1", "--engine", "mujoco", "--bound-s", "6", "--out"])
            .arg(dir.path())
            .arg("--json")
            .arg(&json),
    );
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["settings"]["conditions"], "a1", "{v}");
    assert_eq!(v["settings"]["engine"], "mujoco", "{v}");
    assert_eq!(v["settings"]["actuator"], "linear", "{v}");
    for t in ["com", "lip", "slip"] {
        assert!(v["templates"][t]["reached_mps"].as_f64().unwrap() > 0.0, "{t} moved: {v}");
        // The linear curve gives a turning thigh less than the effort limit.
        let rear = &v["templates"][t]["stance_thigh_torque_rear_nm"];
        assert!(rear["available"].as_f64().unwrap() < 33.5, "{t}: {rear}");
    }
}

/// `--draws`: the experiment again, each draw bounding one tick later, and the spread of
/// every figure over the draws, each value the one its draw's summary holds.
#[test]
fn draws_run_the_experiment_again_one_tick_later_and_give_the_spread() {
    let _machine = exclusive();
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("spread-copy.json");
    let short = ["--engine", "mujoco", "--top", "1", "--ramp", "0.5", "--hold", "1", "--draws", "2"];
    let out =
        run_ok(bound().args(["experiment", "paper"]).args(short).arg("--out").arg(dir.path()).arg("--json").arg(&json));
    let read = |p: &std::path::Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))).unwrap()
    };
    let spread = read(&dir.path().join("spread.json"));
    assert_eq!(spread, read(&json), "--json holds the spread");
    assert_eq!(spread["draws"], 2);
    let draws: Vec<serde_json::Value> =
        (0..2).map(|k| read(&dir.path().join(format!("draw-{k}/summary.json")))).collect();
    assert!(draws[0]["settings"]["command"].as_str().unwrap().starts_with("stand 2 s"), "{}", draws[0]["settings"]);
    assert!(draws[1]["settings"]["command"].as_str().unwrap().starts_with("stand 2.001 s"), "{}", draws[1]["settings"]);
    for t in ["com", "lip", "slip"] {
        for key in ["reached_mps", "joint_speed_p999_radps", "hip_rmse_front_m", "cot", "fell_at_s"] {
            let s = &spread["engines"]["mujoco"][t][key];
            let values: Vec<&serde_json::Value> = draws.iter().map(|d| &d["templates"][t][key]).collect();
            assert_eq!(s["values"].as_array().unwrap().iter().collect::<Vec<_>>(), values, "{t}.{key}: {s}");
            if let (Some(lo), Some(mid), Some(hi)) = (s["min"].as_f64(), s["median"].as_f64(), s["max"].as_f64()) {
                assert!(lo <= mid && mid <= hi, "{t}.{key}: {s}");
            }
        }
    }
    let md = std::fs::read_to_string(dir.path().join("spread.md")).unwrap();
    assert!(String::from_utf8_lossy(&out.stdout).contains(&md), "the spread is printed");
    for t in ["com", "lip", "slip"] {
        assert!(md.contains(&format!("| mujoco | {t} |")), "{md}");
    }
}
