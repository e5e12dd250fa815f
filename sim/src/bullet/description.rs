//! The A1 as a Bullet multibody, derived from the model crate's URDF.
//!
//! As pybullet's URDF importer does (bullet.md): Bullet's link frames are
//! inertial (CoM, principal-axes) frames, joints are set up from
//! `A = parentInertial⁻¹ · parentToJoint` and `B = childInertial⁻¹`, and the
//! URDF inertia is used (diagonalised), not one recomputed from shapes.
//! Massless links on fixed joints (thigh_shoulder, imu_link) merge into
//! their parent; links with mass on fixed joints (the feet) stay links of
//! their own so their contacts are reported apart.

use super::ffi::{bs_link, bs_shape, BS_BOX, BS_CAPSULE_Z, BS_CYLINDER_Z, BS_SPHERE};
use bound_model::{JointKind, Leg, Robot, Shape, JOINTS_PER_LEG, NUM_JOINTS};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// Below this mass a link on a fixed joint is merged into its parent, kg.
const MERGE_MASS_KG: f64 = 1e-6;

/// What Bullet is given, and how to map its numbering back to the stack's.
#[derive(Debug, Clone)]
pub struct Description {
    pub base_mass_kg: f64,
    pub base_inertia_diag: [f64; 3],
    /// The base's inertial frame in the trunk frame.
    pub base_inertial: Isometry3<f64>,
    pub links: Vec<bs_link>,
    pub shapes: Vec<bs_shape>,
    /// Bullet link of each of the 12 joints (legs FR, FL, RR, RL).
    pub joint_link: [usize; NUM_JOINTS],
    /// Bullet link of each foot.
    pub foot_link: [usize; 4],
    /// Effort limit of each joint, N·m (URDF).
    pub effort_nm: [f64; NUM_JOINTS],
    /// Velocity limit of each joint, rad/s (URDF).
    pub velocity_radps: [f64; NUM_JOINTS],
    /// Joint limits, rad (URDF).
    pub limits_rad: [(f64, f64); NUM_JOINTS],
}

/// A body Bullet sees: one URDF link with merged massless children.
struct Body {
    /// `None` for the base.
    joint: Option<usize>,
    parent_body: Option<usize>,
    mass: f64,
    /// Mass-weighted CoM sum and inertia about the reference origin, reference axes.
    first_moment: Vector3<f64>,
    inertia_origin: Matrix3<f64>,
    inertial: Isometry3<f64>,
    inertia_diag: [f64; 3],
}

/// Inertia about the origin of a point-free rigid part: I_com rotated plus Steiner.
fn inertia_about_origin(mass: f64, com: &Vector3<f64>, i_com: &Matrix3<f64>) -> Matrix3<f64> {
    i_com + mass * (Matrix3::identity() * com.norm_squared() - com * com.transpose())
}

/// Principal axes of a symmetric inertia: a right-handed rotation and the diagonal.
fn principal(i: &Matrix3<f64>) -> (UnitQuaternion<f64>, [f64; 3]) {
    let eig = i.symmetric_eigen();
    let mut r = eig.eigenvectors;
    if r.determinant() < 0.0 {
        r.set_column(2, &(-r.column(2)));
    }
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    (rot, [eig.eigenvalues[0], eig.eigenvalues[1], eig.eigenvalues[2]])
}

fn quat_xyzw(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.i, q.j, q.k, q.w]
}

fn v(a: &Vector3<f64>) -> [f64; 3] {
    [a.x, a.y, a.z]
}

impl Description {
    /// `armature_kgm2` is added to each moving body's inertia about its joint axis
    /// (Bullet's multibody has no rotor-inertia term; see `[sim] armature_kgm2`).
    pub fn from_robot(robot: &Robot, armature_kgm2: f64) -> Result<Description, String> {
        // Each URDF link: its body and its frame in the body's reference frame.
        let n = robot.links.len();
        let mut body_of: Vec<Option<(usize, Isometry3<f64>)>> = vec![None; n];
        let mut bodies: Vec<Body> = Vec::new();
        let mut order = vec![robot.root];
        let new_body = |joint, parent_body| Body {
            joint,
            parent_body,
            mass: 0.0,
            first_moment: Vector3::zeros(),
            inertia_origin: Matrix3::zeros(),
            inertial: Isometry3::identity(),
            inertia_diag: [0.0; 3],
        };
        bodies.push(new_body(None, None));
        body_of[robot.root] = Some((0, Isometry3::identity()));
        // Breadth-first, so a parent body always precedes its children.
        let mut i = 0;
        while i < order.len() {
            let link = order[i];
            i += 1;
            let (b, t) = body_of[link].expect("visited");
            for (ji, j) in robot.joints.iter().enumerate().filter(|(_, j)| j.parent == link) {
                let child_mass = robot.links[j.child].mass_kg;
                body_of[j.child] = Some(match j.kind {
                    JointKind::Fixed if child_mass < MERGE_MASS_KG => (b, t * j.origin),
                    JointKind::Fixed | JointKind::Revolute | JointKind::Continuous => {
                        bodies.push(new_body(Some(ji), Some(b)));
                        (bodies.len() - 1, Isometry3::identity())
                    }
                    ref other => {
                        return Err(format!(
                            "joint '{}' is {other:?}; the sim supports revolute and fixed joints",
                            j.name
                        ))
                    }
                });
                order.push(j.child);
            }
        }
        // Mass properties of each body in its reference frame.
        for (link, l) in robot.links.iter().enumerate() {
            let (b, t) = body_of[link].expect("every link is below the root");
            let r = t.rotation.to_rotation_matrix();
            let com = t * nalgebra::Point3::from(l.com_m);
            let body = &mut bodies[b];
            body.mass += l.mass_kg;
            body.first_moment += l.mass_kg * com.coords;
            body.inertia_origin += inertia_about_origin(l.mass_kg, &com.coords, &(r * l.inertia_kgm2 * r.transpose()));
        }
        for body in bodies.iter_mut() {
            let Some(j) = body.joint.map(|j| &robot.joints[j]) else { continue };
            if j.kind != JointKind::Fixed {
                // The body's reference frame is the child link frame, whose axes the joint axis is in.
                let a = j.axis.into_inner();
                body.inertia_origin += armature_kgm2 * a * a.transpose();
            }
        }
        for (bi, body) in bodies.iter_mut().enumerate() {
            if body.mass <= 0.0 {
                return Err(format!("body {bi} has no mass; give its URDF link an <inertial>"));
            }
            let com = body.first_moment / body.mass;
            let i_com =
                body.inertia_origin - body.mass * (Matrix3::identity() * com.norm_squared() - com * com.transpose());
            let (rot, diag) = principal(&i_com);
            body.inertial = Isometry3::from_parts(Translation3::from(com), rot);
            body.inertia_diag = diag.map(|x| x.max(1e-9));
        }
        // Bullet links (bodies 1..), with joints set up from the inertial frames.
        let mut links = Vec::with_capacity(bodies.len() - 1);
        for body in &bodies[1..] {
            let j = &robot.joints[body.joint.expect("non-base bodies have a joint")];
            let parent = &bodies[body.parent_body.expect("non-base bodies have a parent")];
            let (_, parent_link_frame) = body_of[j.parent].expect("visited");
            let a = parent.inertial.inverse() * parent_link_frame * j.origin;
            let b = body.inertial.inverse();
            let fixed = j.kind == JointKind::Fixed;
            links.push(bs_link {
                parent: body.parent_body.expect("parent") as i32 - 1,
                fixed: i32::from(fixed),
                mass: body.mass,
                inertia_diag: body.inertia_diag,
                rot_parent_to_this: quat_xyzw(&(b.rotation * a.rotation.inverse())),
                axis: v(&(b.rotation * j.axis.into_inner())),
                parent_com_to_pivot: v(&a.translation.vector),
                pivot_to_com: v(&(-b.translation.vector)),
                lower: if fixed { 1.0 } else { j.lower_rad },
                upper: if fixed { -1.0 } else { j.upper_rad },
            });
        }
        // Shapes, in their body's inertial frame.
        let mut shapes = Vec::new();
        for (link, l) in robot.links.iter().enumerate() {
            let (b, t) = body_of[link].expect("visited");
            for c in &l.collisions {
                let pose = bodies[b].inertial.inverse() * t * c.origin;
                let (kind, dims) = match &c.shape {
                    Shape::Box { size_m } => (BS_BOX, [size_m.x / 2.0, size_m.y / 2.0, size_m.z / 2.0]),
                    Shape::Sphere { radius_m } => (BS_SPHERE, [*radius_m, 0.0, 0.0]),
                    Shape::Cylinder { radius_m, length_m } => (BS_CYLINDER_Z, [*radius_m, length_m / 2.0, 0.0]),
                    Shape::Capsule { radius_m, length_m } => (BS_CAPSULE_Z, [*radius_m, length_m / 2.0, 0.0]),
                    Shape::Mesh { filename } => {
                        return Err(format!(
                            "link '{}': mesh collisions ({filename}) are not supported; use primitive shapes",
                            l.name
                        ))
                    }
                };
                shapes.push(bs_shape {
                    link: b as i32 - 1,
                    kind,
                    dims,
                    pos: v(&pose.translation.vector),
                    quat: quat_xyzw(&pose.rotation),
                });
            }
        }
        let bullet_link_of_joint = |ji: usize| -> usize {
            let child = robot.joints[ji].child;
            body_of[child].expect("visited").0 - 1
        };
        let mut joint_link = [0; NUM_JOINTS];
        let mut effort_nm = [0.0; NUM_JOINTS];
        let mut velocity_radps = [0.0; NUM_JOINTS];
        let mut limits_rad = [(0.0, 0.0); NUM_JOINTS];
        let mut foot_link = [0; 4];
        for leg in Leg::ALL {
            let chain = robot.leg(leg);
            for (k, &ji) in chain.joints.iter().enumerate() {
                let slot = leg.index() * JOINTS_PER_LEG + k;
                joint_link[slot] = bullet_link_of_joint(ji);
                let j = &robot.joints[ji];
                effort_nm[slot] = j.effort_nm;
                velocity_radps[slot] = j.velocity_radps;
                limits_rad[slot] = (j.lower_rad, j.upper_rad);
            }
            let (foot_body, _) = body_of[chain.foot].expect("visited");
            if foot_body == 0 {
                return Err(format!("{leg} foot is merged into the base"));
            }
            foot_link[leg.index()] = foot_body - 1;
        }
        Ok(Description {
            base_mass_kg: bodies[0].mass,
            base_inertia_diag: bodies[0].inertia_diag,
            base_inertial: bodies[0].inertial,
            links,
            shapes,
            joint_link,
            foot_link,
            effort_nm,
            velocity_radps,
            limits_rad,
        })
    }
}
