//! The robot as the URDF describes it: links, joints, shapes, limits.

use crate::kinematics::LegChain;
use crate::{Leg, ModelError};
use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};
use std::path::Path;

/// How a joint moves.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum JointKind {
    Revolute,
    Continuous,
    Prismatic,
    Fixed,
    /// Floating, planar or spherical: kept, but not driven by the stack.
    Other(String),
}

/// A collision shape, in its link's frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    Box {
        size_m: Vector3<f64>,
    },
    /// Axis along the shape frame's z.
    Cylinder {
        radius_m: f64,
        length_m: f64,
    },
    Capsule {
        radius_m: f64,
        length_m: f64,
    },
    Sphere {
        radius_m: f64,
    },
    Mesh {
        filename: String,
    },
}

/// One collision element of a link.
#[derive(Debug, Clone, PartialEq)]
pub struct Collision {
    /// Shape frame in the link frame.
    pub origin: Isometry3<f64>,
    pub shape: Shape,
}

/// A rigid link.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    pub name: String,
    pub mass_kg: f64,
    /// Centre of mass in the link frame.
    pub com_m: Vector3<f64>,
    /// Inertia about the centre of mass, in link-frame axes.
    pub inertia_kgm2: Matrix3<f64>,
    pub collisions: Vec<Collision>,
    /// The joint whose child this link is (`None` for the root).
    pub parent_joint: Option<usize>,
}

/// A joint between two links.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    pub parent: usize,
    pub child: usize,
    /// Joint frame in the parent link frame.
    pub origin: Isometry3<f64>,
    /// Motion axis in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    pub lower_rad: f64,
    pub upper_rad: f64,
    pub effort_nm: f64,
    pub velocity_radps: f64,
}

/// A legged robot loaded from URDF, with the four leg chains found by name.
#[derive(Debug, Clone)]
pub struct Robot {
    pub name: String,
    pub links: Vec<Link>,
    pub joints: Vec<Joint>,
    /// The root link (the trunk): the body frame.
    pub root: usize,
    pub(crate) legs: Vec<LegChain>,
}

fn vec3(v: &urdf_rs::Vec3) -> Vector3<f64> {
    Vector3::new(v[0], v[1], v[2])
}

/// URDF `origin` (xyz, rpy as fixed-axis roll-pitch-yaw) as an isometry.
fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(vec3(&p.xyz)),
        UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
    )
}

fn shape(g: &urdf_rs::Geometry) -> Shape {
    match g {
        urdf_rs::Geometry::Box { size } => Shape::Box { size_m: vec3(size) },
        urdf_rs::Geometry::Cylinder { radius, length } => Shape::Cylinder { radius_m: *radius, length_m: *length },
        urdf_rs::Geometry::Capsule { radius, length } => Shape::Capsule { radius_m: *radius, length_m: *length },
        urdf_rs::Geometry::Sphere { radius } => Shape::Sphere { radius_m: *radius },
        urdf_rs::Geometry::Mesh { filename, .. } => Shape::Mesh { filename: filename.clone() },
    }
}

fn link(l: &urdf_rs::Link) -> Link {
    let i = &l.inertial.inertia;
    let inertia_inertial = Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz);
    let frame = pose(&l.inertial.origin);
    let r = frame.rotation.to_rotation_matrix();
    Link {
        name: l.name.clone(),
        mass_kg: l.inertial.mass.value,
        com_m: frame.translation.vector,
        inertia_kgm2: r * inertia_inertial * r.transpose(),
        collisions: l
            .collision
            .iter()
            .map(|c| Collision { origin: pose(&c.origin), shape: shape(&c.geometry) })
            .collect(),
        parent_joint: None,
    }
}

fn kind(t: &urdf_rs::JointType) -> JointKind {
    match t {
        urdf_rs::JointType::Revolute => JointKind::Revolute,
        urdf_rs::JointType::Continuous => JointKind::Continuous,
        urdf_rs::JointType::Prismatic => JointKind::Prismatic,
        urdf_rs::JointType::Fixed => JointKind::Fixed,
        other => JointKind::Other(format!("{other:?}").to_lowercase()),
    }
}

impl Robot {
    /// The bundled A1 (`model/a1.urdf`).
    pub fn a1() -> Robot {
        Robot::from_urdf_str(crate::A1_URDF).expect("the bundled a1.urdf is valid (tested)")
    }

    /// Loads a URDF file.
    pub fn from_urdf_file(path: &Path) -> Result<Robot, ModelError> {
        let text = std::fs::read_to_string(path)
            .map_err(|cause| ModelError::Io { path: path.display().to_string(), cause })?;
        Robot::from_urdf_str(&text)
    }

    /// Loads URDF text.
    pub fn from_urdf_str(text: &str) -> Result<Robot, ModelError> {
        let urdf = urdf_rs::read_from_string(text).map_err(|e| ModelError::Urdf(e.to_string()))?;
        let mut links: Vec<Link> = urdf.links.iter().map(link).collect();
        let index = |name: &str, joint: &str| {
            links
                .iter()
                .position(|l| l.name == name)
                .ok_or_else(|| ModelError::DanglingJoint { joint: joint.to_string(), link: name.to_string() })
        };
        let mut joints = Vec::with_capacity(urdf.joints.len());
        for j in &urdf.joints {
            let axis = vec3(&j.axis.xyz);
            let kind = kind(&j.joint_type);
            let axis = if kind == JointKind::Fixed {
                Vector3::x_axis()
            } else {
                Unit::try_new(axis, 1e-12)
                    .ok_or_else(|| ModelError::Urdf(format!("joint '{}' has a zero axis", j.name)))?
            };
            let (lower_rad, upper_rad) = match kind {
                JointKind::Continuous => (f64::NEG_INFINITY, f64::INFINITY),
                _ => (j.limit.lower, j.limit.upper),
            };
            joints.push(Joint {
                name: j.name.clone(),
                kind,
                parent: index(&j.parent.link, &j.name)?,
                child: index(&j.child.link, &j.name)?,
                origin: pose(&j.origin),
                axis,
                lower_rad,
                upper_rad,
                effort_nm: j.limit.effort,
                velocity_radps: j.limit.velocity,
            });
        }
        for (ji, j) in joints.iter().enumerate() {
            if let Some(other) = links[j.child].parent_joint {
                return Err(ModelError::NotATree(format!(
                    "link '{}' is the child of both '{}' and '{}'",
                    links[j.child].name, joints[other].name, j.name
                )));
            }
            links[j.child].parent_joint = Some(ji);
        }
        let roots: Vec<usize> = (0..links.len()).filter(|&i| links[i].parent_joint.is_none()).collect();
        let root = match roots.as_slice() {
            [r] => *r,
            [] => return Err(ModelError::NotATree("no root link (a cycle of joints)".into())),
            many => {
                let names: Vec<&str> = many.iter().map(|&i| links[i].name.as_str()).collect();
                return Err(ModelError::NotATree(format!("several root links: {}", names.join(", "))));
            }
        };
        let mut robot = Robot { name: urdf.name, links, joints, root, legs: Vec::new() };
        robot.legs = Leg::ALL.into_iter().map(|leg| LegChain::find(&robot, leg)).collect::<Result<_, _>>()?;
        Ok(robot)
    }

    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// The kinematic chain of a leg.
    pub fn leg(&self, leg: Leg) -> &LegChain {
        &self.legs[leg.index()]
    }

    /// Radius of a leg's foot sphere (its collision shape), m; 0 if the foot has none.
    /// The foot frame is the sphere's centre, so a foot on flat ground has its frame this high.
    pub fn foot_radius_m(&self, leg: Leg) -> f64 {
        self.links[self.leg(leg).foot]
            .collisions
            .iter()
            .find_map(|c| match c.shape {
                Shape::Sphere { radius_m } => Some(radius_m),
                _ => None,
            })
            .unwrap_or(0.0)
    }

    /// The trunk's collision box (length, width, height), m, if the URDF gives it one.
    pub fn trunk_box_m(&self) -> Option<Vector3<f64>> {
        self.links[self.root].collisions.iter().find_map(|c| match c.shape {
            Shape::Box { size_m } => Some(size_m),
            _ => None,
        })
    }

    /// The hips' height above flat ground in the stand pose ([`crate::STAND_Q_RAD`],
    /// trunk level), m: the mean over the legs of hip above foot centre plus the foot's radius.
    pub fn stand_hip_height_m(&self) -> f64 {
        let height = |leg: Leg| {
            let chain = self.leg(leg);
            chain.hip_position().z - chain.foot_position(crate::STAND_Q_RAD).z + self.foot_radius_m(leg)
        };
        Leg::ALL.iter().map(|&l| height(l)).sum::<f64>() / Leg::ALL.len() as f64
    }

    /// Velocity limits of a leg's joints (URDF), rad/s: hip, thigh, calf.
    pub fn leg_limits_velocity_radps(&self, leg: Leg) -> [f64; 3] {
        self.leg(leg).joints.map(|j| self.joints[j].velocity_radps)
    }

    /// The lowest velocity limit of `leg`'s joints (URDF), rad/s.
    pub fn leg_velocity_limit_radps(&self, leg: Leg) -> f64 {
        self.leg_limits_velocity_radps(leg).into_iter().fold(f64::INFINITY, f64::min)
    }

    /// The lowest velocity limit of any of the legs' joints (URDF), rad/s: the A1's 21.
    pub fn velocity_limit_radps(&self) -> f64 {
        Leg::ALL.iter().map(|&l| self.leg_velocity_limit_radps(l)).fold(f64::INFINITY, f64::min)
    }

    /// Joint limits of a leg, rad, `(lower, upper)` for hip, thigh, calf.
    pub fn leg_limits(&self, leg: Leg) -> [(f64, f64); 3] {
        self.leg(leg).joints.map(|j| (self.joints[j].lower_rad, self.joints[j].upper_rad))
    }

    /// Effort limits of a leg's joints, N·m.
    pub fn leg_effort_nm(&self, leg: Leg) -> [f64; 3] {
        self.leg(leg).joints.map(|j| self.joints[j].effort_nm)
    }

    /// Transform from `ancestor` link frame to `descendant` link frame, through fixed joints only.
    pub(crate) fn fixed_transform(&self, ancestor: usize, descendant: usize) -> Result<Isometry3<f64>, String> {
        let mut t = Isometry3::identity();
        let mut at = descendant;
        while at != ancestor {
            let Some(ji) = self.links[at].parent_joint else {
                return Err(format!("'{}' is not below '{}'", self.links[descendant].name, self.links[ancestor].name));
            };
            let j = &self.joints[ji];
            if j.kind != JointKind::Fixed {
                return Err(format!(
                    "moving joint '{}' lies between '{}' and '{}'",
                    j.name, self.links[ancestor].name, self.links[descendant].name
                ));
            }
            t = j.origin * t;
            at = j.parent;
        }
        Ok(t)
    }
}
