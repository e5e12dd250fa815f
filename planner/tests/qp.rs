//! The stance-force QP: standing, bounding instances against OSQP, and what it reports.

use bound_planner::qp::instances::{request, Rng, STANCE_SETS};
use bound_planner::qp::{ForceRequest, Qp, QpOutcome, QpSolver, QpWeights};
use bound_planner::Planner;
use nalgebra::Vector3;

fn bounding_request(rng: &mut Rng, stance: [bool; 4]) -> ForceRequest {
    request(Planner::a1_default().model(), rng, stance)
}

fn weights() -> QpWeights {
    Planner::a1_default().weights()
}

fn weight_n() -> f64 {
    Planner::a1_default().model().mass_kg * 9.81
}

#[test]
fn standing_forces_carry_the_weight_inside_the_friction_pyramid() {
    let planner = Planner::a1_default();
    let model = planner.model();
    let com = Vector3::new(0.0, 0.0, 0.3 + model.com_body_m.z);
    let req = ForceRequest {
        stance: [true; 4],
        r_foot_m: std::array::from_fn(|i| model.feet_body_m[i] + Vector3::new(0.0, 0.0, 0.3) - com),
        wrench: [0.0, 0.0, weight_n(), 0.0, 0.0, 0.0],
        f_prev: [Vector3::zeros(); 4],
    };
    let sol = Qp::build(&req, &weights()).solve();
    assert_eq!(sol.outcome, QpOutcome::Solved);
    let mu = weights().mu;
    let total: Vector3<f64> = sol.f.iter().sum();
    assert!((total.z - weight_n()).abs() < 0.005 * weight_n(), "sum {total} vs m g {}", weight_n());
    assert!(total.xy().norm() < 0.5);
    for f in &sol.f {
        assert!(f.z > 0.0 && f.x.abs() <= mu * f.z + 1e-6 && f.y.abs() <= mu * f.z + 1e-6, "{f}");
    }
}

#[test]
fn bounding_solutions_satisfy_every_constraint_and_match_osqp() {
    let mut rng = Rng(7);
    let mut worst = 0.0f64;
    let mut cached = QpSolver::default();
    for k in 0..600 {
        let stance = STANCE_SETS[k % 3];
        let req = bounding_request(&mut rng, stance);
        let qp = Qp::build(&req, &weights());
        let sol = qp.solve();
        assert_eq!(sol.outcome, QpOutcome::Solved, "instance {k}");
        let x: Vec<f64> = qp.feet.iter().flat_map(|&i| [sol.f[i].x, sol.f[i].y, sol.f[i].z]).collect();
        let gx = &qp.g * nalgebra::DVector::from_vec(x.clone());
        for r in 0..gx.len() {
            // 1e-5 N: the interior-point tolerance on forces of ~100 N.
            assert!(gx[r] <= qp.h[r] + 1e-5, "instance {k}: constraint {r} violated by {}", gx[r] - qp.h[r]);
        }
        for i in 0..4 {
            if !stance[i] {
                assert_eq!(sol.f[i], Vector3::zeros(), "a swing leg got force");
            }
        }
        let again = cached.solve(&qp);
        assert_eq!(again.outcome, QpOutcome::Solved);
        for i in 0..4 {
            assert!((again.f[i] - sol.f[i]).amax() < 1e-6, "the cached solver agrees with a fresh one");
        }
        let theirs = qp.solve_osqp().unwrap();
        for i in 0..4 {
            worst = worst.max((sol.f[i] - theirs[i]).amax());
        }
    }
    assert!(worst < 0.5, "clarabel and OSQP differ by {worst} N");
}

#[test]
fn an_infeasible_request_is_reported() {
    // Contradictory normal-force bounds: no force exists.
    let mut rng = Rng(3);
    let req = bounding_request(&mut rng, [true, true, false, false]);
    let mut w = weights();
    w.min_fz_n = 100.0;
    w.max_fz_n = 50.0;
    assert_eq!(Qp::build(&req, &w).solve().outcome, QpOutcome::Infeasible);
    // Non-finite input: a failure, not a number.
    let mut bad = bounding_request(&mut rng, [true; 4]);
    bad.wrench[2] = f64::NAN;
    assert_eq!(Qp::build(&bad, &weights()).solve().outcome, QpOutcome::Failed);
    // No stance leg: nothing to solve.
    let none = bounding_request(&mut rng, [false; 4]);
    assert_eq!(Qp::build(&none, &weights()).solve().outcome, QpOutcome::NoStance);
}
