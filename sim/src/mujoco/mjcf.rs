//! MJCF for MuJoCo, written from the URDF (the one description of the robot).
//!
//! Each URDF link becomes a body whose frame is the link frame, placed at its
//! joint's origin; a revolute joint becomes a hinge with the URDF's axis and
//! limits; fixed joints weld (no joint). Inertials are the URDF's
//! (`inertiafromgeom="false"`, `fullinertia`), so the bodies match
//! `bound model --json`. The trunk has a free joint; a plane is the floor and
//! the terrain's boxes are geoms of the world body beside it.
//! Foot geoms are named `<LEG>_foot` so contacts are told apart per foot.

use crate::config::MujocoConfig;
use crate::terrain::Terrain;
use crate::SimConfig;
use bound_model::{JointKind, Leg, Robot, Shape};
use nalgebra::{Isometry3, UnitQuaternion};
use std::fmt::Write;

/// Name of the floor geom.
pub const FLOOR: &str = "floor";
/// Names of the terrain's box geoms: this and the box's index.
pub const TERRAIN_PREFIX: &str = "terrain_";
/// Name of the trunk's free joint.
pub const ROOT_JOINT: &str = "root";
/// Below this mass a link gets no inertial of its own (it is welded to its parent), kg.
const MASSLESS_KG: f64 = 1e-6;
/// Collision bits: robot geoms touch the floor; with self-collision also each other.
const ROBOT_BITS: (u32, u32) = (2, 1);
const ROBOT_BITS_SELF: (u32, u32) = (3, 3);
const FLOOR_BITS: (u32, u32) = (1, 2);

/// The name of a leg's foot geom.
pub fn foot_geom(leg: Leg) -> String {
    format!("{}_foot", leg.name())
}

fn quat_wxyz(q: &UnitQuaternion<f64>) -> String {
    format!("{} {} {} {}", q.w, q.i, q.j, q.k)
}

fn pose_attrs(p: &Isometry3<f64>) -> String {
    let t = p.translation.vector;
    format!("pos=\"{} {} {}\" quat=\"{}\"", t.x, t.y, t.z, quat_wxyz(&p.rotation))
}

fn three(v: [f64; 3]) -> String {
    format!("{} {} {}", v[0], v[1], v[2])
}

/// The MJCF text of `robot` under `cfg`.
pub fn write(robot: &Robot, cfg: &SimConfig, terrain: &Terrain) -> Result<String, String> {
    let mj = &cfg.mujoco;
    let mut x = String::new();
    let _ = writeln!(x, "<mujoco model=\"{}\">", robot.name);
    x.push_str("  <compiler angle=\"radian\" inertiafromgeom=\"false\" autolimits=\"true\"/>\n");
    let _ = writeln!(
        x,
        "  <option timestep=\"{}\" gravity=\"0 0 {}\" cone=\"{}\" impratio=\"{}\" integrator=\"{}\" iterations=\"{}\" noslip_iterations=\"{}\"/>",
        cfg.dt_s, -cfg.gravity_mps2, mj.cone, mj.impratio, mj.integrator, mj.iterations, mj.noslip_iterations
    );
    let _ = writeln!(x, "  <size njmax=\"500\" nconmax=\"200\"/>");
    x.push_str("  <worldbody>\n");
    let _ = writeln!(
        x,
        "    <geom name=\"{FLOOR}\" type=\"plane\" size=\"0 0 1\" {}/>",
        contact_attrs(mj, cfg.friction, FLOOR_BITS)
    );
    terrain_geoms(terrain, &contact_attrs(mj, cfg.friction, FLOOR_BITS), &mut x);
    body(robot, robot.root, None, cfg, 2, &mut x)?;
    x.push_str("  </worldbody>\n</mujoco>\n");
    Ok(x)
}

/// The terrain's boxes as geoms of the world body. (MuJoCo 2.2's collision pass costs about
/// 0.6 µs a step for each such geom wherever it lies, measured: keep strips short and narrow.)
fn terrain_geoms(terrain: &Terrain, contact: &str, x: &mut String) {
    for (k, b) in terrain.boxes().iter().enumerate() {
        let _ = writeln!(
            x,
            "    <geom name=\"{TERRAIN_PREFIX}{k}\" type=\"box\" size=\"{} {} {}\" {} {contact}/>",
            b.half_m.x,
            b.half_m.y,
            b.half_m.z,
            pose_attrs(&b.pose_world),
        );
    }
}

fn contact_attrs(mj: &MujocoConfig, friction: f64, bits: (u32, u32)) -> String {
    format!(
        "contype=\"{}\" conaffinity=\"{}\" condim=\"{}\" friction=\"{} {} {}\" solref=\"{} {}\" solimp=\"{}\"",
        bits.0,
        bits.1,
        mj.condim,
        friction,
        mj.torsional_friction,
        mj.rolling_friction,
        mj.solref[0],
        mj.solref[1],
        three(mj.solimp)
    )
}

/// Writes link `link` (entered through joint `via`) and everything below it.
fn body(
    robot: &Robot,
    link: usize,
    via: Option<usize>,
    cfg: &SimConfig,
    depth: usize,
    x: &mut String,
) -> Result<(), String> {
    let pad = "  ".repeat(depth);
    let l = &robot.links[link];
    let placement = match via {
        Some(j) => pose_attrs(&robot.joints[j].origin),
        // The free joint's initial pose is set at reset.
        None => "pos=\"0 0 0\"".to_string(),
    };
    let _ = writeln!(x, "{pad}<body name=\"{}\" {placement}>", l.name);
    let inner = format!("{pad}  ");
    match via.map(|j| &robot.joints[j]) {
        None => {
            let _ = writeln!(x, "{inner}<freejoint name=\"{ROOT_JOINT}\"/>");
        }
        Some(j) => match j.kind {
            JointKind::Fixed => {}
            JointKind::Revolute | JointKind::Continuous => {
                let a = j.axis.into_inner();
                let range = if j.kind == JointKind::Revolute {
                    format!(" range=\"{} {}\"", j.lower_rad, j.upper_rad)
                } else {
                    String::new()
                };
                let _ = writeln!(
                    x,
                    "{inner}<joint name=\"{}\" type=\"hinge\" axis=\"{} {} {}\"{range} armature=\"{}\" frictionloss=\"{}\" solreflimit=\"{} {}\" solimplimit=\"{}\"/>",
                    j.name,
                    a.x,
                    a.y,
                    a.z,
                    cfg.armature_kgm2,
                    cfg.joint_friction_nm,
                    cfg.mujoco.limit_solref[0],
                    cfg.mujoco.limit_solref[1],
                    three(cfg.mujoco.limit_solimp)
                );
            }
            ref other => {
                return Err(format!("joint '{}' is {other:?}; the sim supports revolute and fixed joints", j.name))
            }
        },
    }
    if l.mass_kg >= MASSLESS_KG {
        let i = &l.inertia_kgm2;
        let _ = writeln!(
            x,
            "{inner}<inertial pos=\"{}\" mass=\"{}\" fullinertia=\"{} {} {} {} {} {}\"/>",
            three([l.com_m.x, l.com_m.y, l.com_m.z]),
            l.mass_kg,
            i[(0, 0)],
            i[(1, 1)],
            i[(2, 2)],
            i[(0, 1)],
            i[(0, 2)],
            i[(1, 2)]
        );
    }
    let foot_of = Leg::ALL.into_iter().find(|&leg| robot.leg(leg).foot == link);
    let bits = if cfg.self_collision { ROBOT_BITS_SELF } else { ROBOT_BITS };
    for (k, c) in l.collisions.iter().enumerate() {
        let (kind, size) = match &c.shape {
            Shape::Box { size_m } => ("box", three([size_m.x / 2.0, size_m.y / 2.0, size_m.z / 2.0])),
            Shape::Sphere { radius_m } => ("sphere", format!("{radius_m}")),
            Shape::Cylinder { radius_m, length_m } => ("cylinder", format!("{radius_m} {}", length_m / 2.0)),
            Shape::Capsule { radius_m, length_m } => ("capsule", format!("{radius_m} {}", length_m / 2.0)),
            Shape::Mesh { filename } => {
                return Err(format!(
                    "link '{}': mesh collisions ({filename}) are not supported; use primitive shapes",
                    l.name
                ))
            }
        };
        let name = match (foot_of, k) {
            (Some(leg), 0) => foot_geom(leg),
            _ => format!("{}_{k}", l.name),
        };
        let _ = writeln!(
            x,
            "{inner}<geom name=\"{name}\" type=\"{kind}\" size=\"{size}\" {} {}/>",
            pose_attrs(&c.origin),
            contact_attrs(&cfg.mujoco, cfg.friction, bits)
        );
    }
    for (ji, j) in robot.joints.iter().enumerate().filter(|(_, j)| j.parent == link) {
        body(robot, j.child, Some(ji), cfg, depth + 1, x)?;
    }
    let _ = writeln!(x, "{pad}</body>");
    Ok(())
}
