//! The A1 model against its URDF, finite differences, closed forms and itself.

use bound_model::{stand_q_all, IkError, Leg, ModelError, Robot, STAND_Q_RAD};
use nalgebra::Vector3;
use proptest::prelude::*;

/// a1.md's numbers, for the closed-form check.
const HIP_X: f64 = 0.1805;
const HIP_Y: f64 = 0.047;
const ABDUCTION: f64 = 0.0838;
const THIGH: f64 = 0.2;
const CALF: f64 = 0.2;

/// The textbook A1 leg, body frame, written from a1.md rather than the URDF.
fn closed_form_fk(leg: Leg, q: [f64; 3]) -> Vector3<f64> {
    let fx = if leg.is_front() { 1.0 } else { -1.0 };
    let sy = if leg.is_right() { -1.0 } else { 1.0 };
    let (q0, q1, q2) = (q[0], q[1], q[2]);
    let x = -THIGH * q1.sin() - CALF * (q1 + q2).sin();
    let z = -THIGH * q1.cos() - CALF * (q1 + q2).cos();
    let d = sy * ABDUCTION;
    Vector3::new(fx * HIP_X + x, sy * HIP_Y + d * q0.cos() - z * q0.sin(), d * q0.sin() + z * q0.cos())
}

/// Parsed once: every property-test case shares it.
fn a1() -> &'static Robot {
    static ROBOT: std::sync::OnceLock<Robot> = std::sync::OnceLock::new();
    ROBOT.get_or_init(Robot::a1)
}

fn q_in_limits(robot: &Robot, leg: Leg, u: [f64; 3]) -> [f64; 3] {
    let lim = robot.leg_limits(leg);
    [0, 1, 2].map(|i| lim[i].0 + u[i] * (lim[i].1 - lim[i].0))
}

fn unit3() -> impl Strategy<Value = [f64; 3]> {
    [0.0..1.0f64, 0.0..1.0f64, 0.0..1.0f64]
}

fn leg() -> impl Strategy<Value = Leg> {
    prop::sample::select(Leg::ALL.to_vec())
}

#[test]
fn total_mass_is_12_78_kg() {
    let m = a1().total_mass_kg();
    assert!((m - 12.78).abs() < 0.005, "{m}");
}

/// How far below the trunk's origin unitree_guide's stand pose puts the feet, m (a height
/// that clippy takes for 1/π, which would stop `cargo clippy --all-targets`).
#[allow(clippy::approx_constant)]
const STAND_FOOT_BELOW_HIP_M: f64 = 0.318;

#[test]
fn standing_feet_where_unitree_guide_puts_them() {
    let robot = a1();
    for leg in Leg::ALL {
        let p = robot.foot_position(leg, STAND_Q_RAD);
        let sy = if leg.is_right() { -1.0 } else { 1.0 };
        assert!((p.y - sy * 0.1308).abs() < 1e-9, "{leg} {p}");
        assert!((p.z + STAND_FOOT_BELOW_HIP_M).abs() < 1e-3, "{leg} {p}");
        // 6.4 mm behind the hip: control.md's "±0.1805" is the hip's x.
        let fx = if leg.is_front() { 1.0 } else { -1.0 };
        assert!((p.x - (fx * 0.1805 - 0.0064)).abs() < 1e-3, "{leg} {p}");
    }
}

#[test]
fn every_leg_has_closed_form_ik() {
    let robot = a1();
    assert!(Leg::ALL.iter().all(|&l| robot.leg(l).has_closed_form_ik()));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    /// Chain FK equals the tree FK used for mass properties and the textbook formula.
    #[test]
    fn fk_follows_the_urdf_chain(leg in leg(), u in unit3()) {
        let robot = a1();
        let q = q_in_limits(robot, leg, u);
        let p = robot.foot_position(leg, q);
        let mut all = stand_q_all();
        all[leg.index() * 3..][..3].copy_from_slice(&q);
        let poses = robot.link_poses(&all);
        let foot = poses[robot.link_index(&leg.foot_link()).unwrap()].translation.vector;
        prop_assert!((p - foot).norm() < 1e-12, "chain {p} tree {foot}");
        prop_assert!((p - closed_form_fk(leg, q)).norm() < 1e-12);
    }

    #[test]
    fn jacobian_matches_finite_differences(leg in leg(), u in unit3()) {
        let robot = a1();
        let q = q_in_limits(robot, leg, u);
        let jac = robot.foot_jacobian(leg, q);
        let h = 1e-6;
        for i in 0..3 {
            let (mut qp, mut qm) = (q, q);
            qp[i] += h;
            qm[i] -= h;
            let fd = (robot.foot_position(leg, qp) - robot.foot_position(leg, qm)) / (2.0 * h);
            prop_assert!((jac.column(i) - fd).norm() < 1e-8, "column {i}: {} vs {fd}", jac.column(i));
        }
    }

    /// IK of FK lands on the same foot position, within the limits; and on the
    /// same angles whenever the foot is below the hip axis (the branch IK prefers).
    #[test]
    fn ik_inverts_fk(leg in leg(), u in unit3()) {
        let robot = a1();
        let q = q_in_limits(robot, leg, u);
        let target = robot.foot_position(leg, q);
        let sol = robot.inverse_kinematics(leg, &target).unwrap();
        prop_assert!((robot.foot_position(leg, sol) - target).norm() < 1e-9);
        for (i, (lo, hi)) in robot.leg_limits(leg).into_iter().enumerate() {
            prop_assert!(sol[i] >= lo - 1e-9 && sol[i] <= hi + 1e-9);
        }
        let foot_below = -THIGH * q[1].cos() - CALF * (q[1] + q[2]).cos() < 0.0;
        if foot_below {
            for i in 0..3 {
                prop_assert!((sol[i] - q[i]).abs() < 1e-7, "{leg} q {q:?} sol {sol:?}");
            }
        }
    }

    /// Right legs mirror left legs in y (with the hip angle negated); rear legs
    /// are front legs moved back by the hip spacing.
    #[test]
    fn mirrored_legs_agree(u in unit3()) {
        let robot = a1();
        let q = q_in_limits(robot, Leg::FL, u);
        let mirrored = [-q[0], q[1], q[2]];
        let fl = robot.foot_position(Leg::FL, q);
        let fr = robot.foot_position(Leg::FR, mirrored);
        prop_assert!((fl - Vector3::new(fr.x, -fr.y, fr.z)).norm() < 1e-12);
        let rl = robot.foot_position(Leg::RL, q);
        prop_assert!((fl - rl - Vector3::new(2.0 * HIP_X, 0.0, 0.0)).norm() < 1e-12);
        let (jl, jr) = (robot.foot_jacobian(Leg::FL, q), robot.foot_jacobian(Leg::FR, mirrored));
        for i in 0..3 {
            let s = if i == 0 { -1.0 } else { 1.0 };
            prop_assert!((jl[(0, i)] - s * jr[(0, i)]).abs() < 1e-12);
            prop_assert!((jl[(1, i)] + s * jr[(1, i)]).abs() < 1e-12);
        }
    }
}

#[test]
fn mass_properties_of_the_standing_robot() {
    let robot = a1();
    let mp = robot.mass_properties(&stand_q_all());
    assert!((mp.total_mass_kg - 12.776).abs() < 1e-9);
    // Legs symmetric left/right: the CoM's y is the trunk's offset scaled by its mass share.
    let trunk_share = 6.0 / 12.776;
    assert!((mp.com_m.y - 0.0041 * trunk_share).abs() < 2e-4, "{}", mp.com_m);
    assert!(mp.com_m.z < 0.0 && mp.com_m.z > -0.1, "{}", mp.com_m);
    let i = mp.inertia_com_kgm2;
    assert!((i - i.transpose()).norm() < 1e-12);
    let eig = i.symmetric_eigen().eigenvalues;
    assert!(eig.iter().all(|&e| e > 0.0), "{eig}");
    // The whole body is far stiffer in pitch and yaw than the trunk alone.
    assert!(i[(1, 1)] > 2.0 * 0.0377999 && i[(2, 2)] > 2.0 * 0.0456542, "{i}");
    // Folding the legs in brings mass closer to the CoM: less pitch inertia.
    let mut folded = stand_q_all();
    for leg in 0..4 {
        folded[leg * 3 + 1] = 1.2;
        folded[leg * 3 + 2] = -2.6;
    }
    assert!(robot.mass_properties(&folded).inertia_com_kgm2[(1, 1)] < i[(1, 1)]);
}

#[test]
fn ik_errors_say_why() {
    let robot = a1();
    let far = Vector3::new(0.18, -0.13, -0.5);
    let e = robot.inverse_kinematics(Leg::FR, &far).unwrap_err();
    assert!(matches!(e, IkError::Unreachable { .. }), "{e}");
    assert!(e.to_string().contains("out of reach"), "{e}");
    let inside = Vector3::new(0.18, -0.05, 0.0);
    assert!(matches!(robot.inverse_kinematics(Leg::FR, &inside), Err(IkError::Unreachable { .. })));
    // Reachable by the chain only with the hip abducted past its 0.80 rad limit.
    let q = [1.2, 0.67, -1.3];
    let target = robot.foot_position(Leg::FL, q);
    let e = robot.inverse_kinematics(Leg::FL, &target).unwrap_err();
    match &e {
        IkError::JointLimit { joint, .. } => assert_eq!(joint, "FL_hip_joint"),
        other => panic!("expected a joint-limit error, got {other}"),
    }
    assert!(e.to_string().contains("outside its limits"));
}

#[test]
fn malformed_and_incomplete_urdfs_are_clear_errors() {
    let e = Robot::from_urdf_str("<robot name='x'><link name='a'>").unwrap_err();
    assert!(matches!(e, ModelError::Urdf(_)), "{e}");
    let without_rl: String = bound_model::A1_URDF.replace("RL_hip_joint", "RL_abduction");
    let e = Robot::from_urdf_str(&without_rl).unwrap_err();
    assert!(
        e.to_string().contains("no joint named 'RL_hip_joint'") && e.to_string().contains("{leg}_hip_joint"),
        "{e}"
    );
    let dangling = bound_model::A1_URDF.replace("<child link=\"FR_calf\"/>", "<child link=\"FR_shin\"/>");
    assert!(Robot::from_urdf_str(&dangling).unwrap_err().to_string().contains("FR_shin"));
    let e = Robot::from_urdf_file(std::path::Path::new("/nonexistent/a1.urdf")).unwrap_err();
    assert!(e.to_string().contains("cannot read /nonexistent/a1.urdf"));
}

/// A variant with longer shanks: the model follows its URDF, not the A1's numbers.
#[test]
fn a_user_variant_follows_its_own_urdf() {
    let long = bound_model::A1_URDF.replace(
        "<joint name=\"FL_foot_fixed\" type=\"fixed\">\n    <parent link=\"FL_calf\"/>\n    <child link=\"FL_foot\"/>\n    <origin xyz=\"0 0 -0.2\"",
        "<joint name=\"FL_foot_fixed\" type=\"fixed\">\n    <parent link=\"FL_calf\"/>\n    <child link=\"FL_foot\"/>\n    <origin xyz=\"0.01 0 -0.25\"",
    );
    assert_ne!(long, bound_model::A1_URDF, "the replacement must hit");
    let robot = Robot::from_urdf_str(&long).unwrap();
    // The foot's x offset breaks the A1 shape: IK falls back to the numeric solver.
    assert!(!robot.leg(Leg::FL).has_closed_form_ik());
    let p = robot.foot_position(Leg::FL, [0.0, 0.0, -std::f64::consts::FRAC_PI_2]);
    // The calf turned -90 degrees points its (0.01, 0, -0.25) foot offset forward.
    assert!((p - Vector3::new(0.1805 + 0.25, 0.1308, -0.2 + 0.01)).norm() < 1e-9, "{p}");
    let target = robot.foot_position(Leg::FL, STAND_Q_RAD);
    let q = robot.inverse_kinematics(Leg::FL, &target).unwrap();
    assert!((robot.foot_position(Leg::FL, q) - target).norm() < 1e-9);
}

#[test]
fn a1_urdf_passes_check_urdf() {
    let tool = std::path::Path::new("/usr/bin/check_urdf");
    assert!(tool.exists(), "check_urdf is missing: install liburdfdom-tools (./bound does this)");
    let urdf = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("a1.urdf");
    let out = std::process::Command::new(tool).arg(&urdf).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && text.contains("root Link: trunk has 5 child(ren)"), "{text}");
}

#[test]
fn a_legs_drawn_points_end_at_its_foot_and_its_hip() {
    let robot = bound_model::Robot::a1();
    for leg in bound_model::Leg::ALL {
        let q = [0.1, 0.8, -1.6];
        let p = robot.leg(leg).joint_points(q);
        assert!((p[0] - robot.leg(leg).hip_position()).norm() < 1e-12);
        assert!((p[3] - robot.foot_position(leg, q)).norm() < 1e-12);
        // Thigh and calf lengths of the A1 (a1.md: 0.2 m each).
        assert!(((p[2] - p[1]).norm() - 0.2).abs() < 1e-9, "{leg:?} thigh {}", (p[2] - p[1]).norm());
        assert!(((p[3] - p[2]).norm() - 0.2).abs() < 1e-9, "{leg:?} calf {}", (p[3] - p[2]).norm());
    }
}
