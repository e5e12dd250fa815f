//! The stance-force QP: standing, bounding instances against OSQP, and what it reports.

use bound_planner::qp::instances::{request, Rng, STANCE_SETS};
use bound_planner::qp::{FootTorques, ForceRequest, Qp, QpOutcome, QpSolver, QpWeights};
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
        torques: [None; 4],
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

/// The joint torques of each stance foot's force in the stand pose, trunk level, with
/// each joint allowed `limit_nm` either way.
fn stand_torques(stance: [bool; 4], limit_nm: f64) -> [Option<FootTorques>; 4] {
    let robot = bound_model::Robot::a1();
    std::array::from_fn(|i| {
        stance[i].then(|| {
            let jac = robot.foot_jacobian(bound_model::Leg::ALL[i], bound_model::STAND_Q_RAD);
            FootTorques { tau_per_f: -jac.transpose(), range_nm: [(-limit_nm, limit_nm); 3] }
        })
    })
}

fn joint_torques(req: &ForceRequest, f: &[Vector3<f64>; 4]) -> Vec<f64> {
    (0..4).filter_map(|i| req.torques[i].map(|t| t.tau_per_f * f[i])).flat_map(|t| [t.x, t.y, t.z]).collect()
}

#[test]
fn torque_rows_keep_every_joint_within_its_motor_and_the_cached_solver_follows_them() {
    let mut rng = Rng(11);
    let mut cached = QpSolver::default();
    let mut bound_somewhere = 0;
    for k in 0..300 {
        let stance = STANCE_SETS[k % 3];
        let free = bounding_request(&mut rng, stance);
        let free_tau = joint_torques(
            &ForceRequest { torques: stand_torques(stance, 1.0), ..free.clone() },
            &Qp::build(&free, &weights()).solve().f,
        );
        let peak_free = free_tau.iter().fold(0.0f64, |m, t| m.max(t.abs()));
        // Limits that change from instance to instance (the motors' speeds change): the
        // cached solver must take the new G and h, not the first ones.
        let limit = 4.0 + (k % 7) as f64;
        let req = ForceRequest { torques: stand_torques(stance, limit), ..free };
        let qp = Qp::build(&req, &weights());
        let sol = qp.solve();
        assert_eq!(sol.outcome, QpOutcome::Solved, "instance {k}");
        for t in joint_torques(&req, &sol.f) {
            assert!(t.abs() <= limit + 1e-5, "instance {k}: {t:.3} N m past {limit}");
        }
        bound_somewhere += usize::from(peak_free > limit + 1.0);
        let again = cached.solve(&qp);
        for i in 0..4 {
            assert!((again.f[i] - sol.f[i]).amax() < 1e-5, "instance {k}: cached {} fresh {}", again.f[i], sol.f[i]);
        }
        let theirs = qp.solve_osqp().unwrap();
        for i in 0..4 {
            assert!((sol.f[i] - theirs[i]).amax() < 0.5, "instance {k}: clarabel {} OSQP {}", sol.f[i], theirs[i]);
        }
    }
    assert!(bound_somewhere > 100, "the limits bind in {bound_somewhere} of 300 instances");
}
