//! The world beyond a flat floor and a robot as rated, in each engine: terrain (the boxes
//! are where the terrain says, the feet stand on them, both engines build the same ground),
//! a payload and weaker motors that the controllers are not told of.

#[macro_use]
mod common;

use bound_model::{stand_q_all, Leg};
use bound_sim::{Engine, Sim, SimConfig};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// The A1 in `engine` on the terrain of this `[sim.terrain]` overlay.
fn sim_on(engine: Engine, terrain_toml: &str) -> Sim {
    let text = format!("[sim]\nengine = \"{}\"\n[sim.terrain]\n{terrain_toml}", engine.name());
    let cfg = bound_config::Config::with_overrides(&text, "terrain.toml").unwrap();
    Sim::new(SimConfig::from_config(&cfg).unwrap(), bound_model::Robot::a1()).expect("the A1 simulates on terrain")
}

/// Drops the standing robot at `x_m`, its trunk tilted to the plane through the ground under
/// its feet, from 1.5 cm above it, and holds the stand pose for 1.5 s.
fn stand_at(sim: &mut Sim, x_m: f64) {
    let flat_height = sim.trunk_pose().translation.z - sim.terrain().height_at(0.0, 0.0);
    let q = stand_q_all();
    let feet: Vec<Vector3<f64>> = Leg::ALL.iter().map(|&l| sim.foot_position_world(l) + Vector3::x() * x_m).collect();
    let ground: Vec<f64> = feet.iter().map(|p| sim.terrain().height_at(p.x, p.y)).collect();
    // Legs FR, FL, RR, RL: front minus rear over the length, left minus right over the width.
    let mean = |a: usize, b: usize| 0.5 * (ground[a] + ground[b]);
    let pitch = ((mean(0, 1) - mean(2, 3)) / (feet[0].x - feet[2].x)).atan();
    let roll = ((mean(1, 3) - mean(0, 2)) / (feet[1].y - feet[0].y)).atan();
    let lift = flat_height + ground.iter().sum::<f64>() / 4.0 + 0.015;
    // Nose up is a negative rotation about +y; left up is a positive one about +x.
    let rotation = UnitQuaternion::from_euler_angles(roll, -pitch, 0.0);
    let pose = Isometry3::from_parts(Translation3::new(x_m, 0.0, lift), rotation);
    sim.reset_to(&pose, &q).unwrap();
    let cmd = Sim::hold_command(&q, 200.0, 4.0);
    for _ in 0..1500 {
        sim.step(&cmd);
    }
}

/// How far each foot's lowest point is from the terrain's height under it, m.
fn foot_gaps(sim: &Sim) -> Vec<f64> {
    Leg::ALL
        .iter()
        .map(|&l| {
            let p = sim.foot_position_world(l);
            p.z - sim.robot().foot_radius_m(l) - sim.terrain().height_at(p.x, p.y)
        })
        .collect()
}

fn weight_n(sim: &Sim) -> f64 {
    sim.robot().total_mass_kg() * sim.config().gravity_mps2
}

/// Standing still, the feet rest on the terrain's surface and carry the weight alone.
fn assert_stands_on_the_ground(sim: &Sim, what: &str) {
    let gaps = foot_gaps(sim);
    // MuJoCo's soft contact lets a foot sink about 1.3 mm at rest (config, [sim.mujoco]).
    assert!(gaps.iter().all(|g| g.abs() < 0.004), "{}, {what}: feet off the surface by {gaps:?} m", sim.engine());
    let vertical: f64 = Leg::ALL.iter().map(|&l| sim.foot_force_world(l).z).sum();
    assert!((vertical - weight_n(sim)).abs() < 0.03 * weight_n(sim), "{what}: the feet carry {vertical} N");
    assert!(sim.non_foot_contact_n() < 1e-6, "{what}: only the feet touch the ground");
    assert!(sim.trunk_velocity().norm() < 0.02, "{what}: still moving at {} m/s", sim.trunk_velocity().norm());
}

fn a_raised_start_puts_the_robot_on_it(engine: Engine) {
    let flat = sim_on(engine, "kind = \"flat\"\n");
    let mut raised = sim_on(engine, "kind = \"steps\"\nheight_m = -0.05\n");
    assert!((raised.trunk_pose().translation.z - flat.trunk_pose().translation.z - 0.05).abs() < 1e-9);
    stand_at(&mut raised, 0.0);
    assert_stands_on_the_ground(&raised, "a 5 cm raised start");
}

fn the_feet_stand_on_a_step_and_beside_it(engine: Engine) {
    let mut sim = sim_on(engine, "kind = \"steps\"\nheight_m = 0.04\nstart_m = 1.0\ntread_m = 1.0\n");
    // Front feet on the 4 cm step (it begins at x = 1), rear feet on the floor.
    stand_at(&mut sim, 0.9);
    assert_stands_on_the_ground(&sim, "half on a 4 cm step");
    let (front, rear) = (sim.foot_position_world(Leg::FR).z, sim.foot_position_world(Leg::RR).z);
    assert!((front - rear - 0.04).abs() < 0.004, "front feet {front} m, rear {rear} m");
}

fn the_feet_stand_on_a_ramp(engine: Engine) {
    let mut sim = sim_on(engine, "kind = \"slope\"\nangle_deg = 10.0\nstart_m = 0.5\nlength_m = 4.0\n");
    stand_at(&mut sim, 1.5);
    assert_stands_on_the_ground(&sim, "a 10 degree ramp");
    // Friction holds it: the ground pushes uphill (-x) against the slope's pull.
    let along: f64 = Leg::ALL.iter().map(|&l| sim.foot_force_world(l).x).sum();
    let expect = -weight_n(&sim) * 10f64.to_radians().sin() * 10f64.to_radians().cos();
    assert!(
        along < 0.0 && along.abs() < 2.0 * expect.abs(),
        "the ground's pull along x: {along} N ({expect} on a rigid body)"
    );
}

fn rough_tiles_carry_the_robot_at_their_height(engine: Engine) {
    let mut sim = sim_on(engine, "kind = \"rough\"\nheight_m = 0.04\ntile_m = 0.2\nseed = 3\nstart_m = 0.5\n");
    stand_at(&mut sim, 2.0);
    let gaps = foot_gaps(&sim);
    // A foot on a tile's edge rests on the edge, above the tile's face beside it.
    assert!(gaps.iter().all(|g| *g > -0.004 && *g < 0.04), "feet {gaps:?} m above the tiles");
    assert!(sim.non_foot_contact_n() < 1e-6, "only the feet touch the tiles");
    let vertical: f64 = Leg::ALL.iter().map(|&l| sim.foot_force_world(l).z).sum();
    assert!((vertical - weight_n(&sim)).abs() < 0.03 * weight_n(&sim), "the tiles carry {vertical} N");
}

in_both_engines!(
    a_raised_start_puts_the_robot_on_it,
    the_feet_stand_on_a_step_and_beside_it,
    the_feet_stand_on_a_ramp,
    rough_tiles_carry_the_robot_at_their_height,
    a_payload_weighs_on_the_feet_where_it_sits,
);

#[test]
fn both_engines_stand_the_same_on_the_same_rough_ground() {
    let terrain = "kind = \"rough\"\nheight_m = 0.03\nseed = 11\nstart_m = 0.5\n";
    let (mut b, mut m) = (sim_on(Engine::Bullet, terrain), sim_on(Engine::Mujoco, terrain));
    assert_eq!(b.terrain(), m.terrain(), "one terrain for both");
    stand_at(&mut b, 1.7);
    stand_at(&mut m, 1.7);
    let (zb, zm) = (b.trunk_pose().translation.z, m.trunk_pose().translation.z);
    assert!((zb - zm).abs() < 0.005, "trunk at {zb} m in Bullet, {zm} m in MuJoCo");
    for leg in Leg::ALL {
        let (pb, pm) = (b.foot_position_world(leg), m.foot_position_world(leg));
        assert!((pb - pm).norm() < 0.01, "{leg}: foot at {pb:?} in Bullet, {pm:?} in MuJoCo");
    }
}

/// A payload the controllers are not told of: the feet carry it, where it is strapped.
fn a_payload_weighs_on_the_feet_where_it_sits(engine: Engine) {
    let plain = sim_on(engine, "kind = \"flat\"\n");
    let text = format!("[sim]\nengine = \"{}\"\npayload_kg = 5.0\npayload_offset_m = [0.1, 0.0, 0.0]\n", engine.name());
    let cfg = bound_config::Config::with_overrides(&text, "payload.toml").unwrap();
    let mut sim = Sim::new(SimConfig::from_config(&cfg).unwrap(), bound_model::Robot::a1()).unwrap();
    assert!((sim.robot().total_mass_kg() - plain.robot().total_mass_kg() - 5.0).abs() < 1e-9);
    stand_at(&mut sim, 0.0);
    let fz = |l: Leg| sim.foot_force_world(l).z;
    let vertical: f64 = Leg::ALL.iter().map(|&l| fz(l)).sum();
    assert!((vertical - weight_n(&sim)).abs() < 0.03 * weight_n(&sim), "the feet carry {vertical} N");
    let (front, rear) = (fz(Leg::FR) + fz(Leg::FL), fz(Leg::RR) + fz(Leg::RL));
    let mut unloaded = plain;
    stand_at(&mut unloaded, 0.0);
    let plain_front = unloaded.foot_force_world(Leg::FR).z + unloaded.foot_force_world(Leg::FL).z;
    assert!(
        front - plain_front > 0.5 * 5.0 * 9.81,
        "10 cm forward, the front feet take most of it: {front} vs {plain_front} N (rear {rear})"
    );
}

#[test]
fn a_weaker_motor_gives_its_share_of_the_rated_torque() {
    let cfg = bound_config::Config::with_overrides("[sim]\nmotor_torque_scale = 0.8\n", "weak.toml").unwrap();
    let mut sim = Sim::new(SimConfig::from_config(&cfg).unwrap(), bound_model::Robot::a1()).unwrap();
    let mut cmd =
        bound_types::bound::A1Command { mode: bound_types::bound::A1Command::MODE_SERVO, ..Default::default() };
    cmd.tau_ff[1] = 100.0;
    sim.step(&cmd);
    let effort = sim.robot().joints[sim.robot().leg(Leg::FR).joints[1]].effort_nm;
    // At rest the linear curve gives the whole (scaled) effort.
    assert!((sim.applied_torques()[1] - 0.8 * effort).abs() < 1e-9, "{} N m of {effort}", sim.applied_torques()[1]);
}
