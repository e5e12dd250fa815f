//! Whole-body mass properties for a joint configuration.

use crate::{JointKind, Leg, Robot, JOINTS_PER_LEG, NUM_JOINTS};
use nalgebra::{Isometry3, Matrix3, UnitQuaternion, Vector3};

/// Mass, centre of mass and inertia of the whole robot, body frame.
#[derive(Debug, Clone, PartialEq)]
pub struct MassProperties {
    pub total_mass_kg: f64,
    /// Centre of mass in the body frame.
    pub com_m: Vector3<f64>,
    /// Composite inertia about the centre of mass, body-frame axes.
    pub inertia_com_kgm2: Matrix3<f64>,
}

impl Robot {
    /// Index into a 12-joint vector of each joint, for the leg joints.
    fn joint_slot(&self, joint: usize) -> Option<usize> {
        Leg::ALL.into_iter().find_map(|leg| {
            self.leg(leg).joints.iter().position(|&j| j == joint).map(|i| leg.index() * JOINTS_PER_LEG + i)
        })
    }

    /// Every link's frame in the body frame for joint angles `q` (legs FR,
    /// FL, RR, RL; joints not in a leg held at zero).
    pub fn link_poses(&self, q: &[f64; NUM_JOINTS]) -> Vec<Isometry3<f64>> {
        let mut poses: Vec<Option<Isometry3<f64>>> = vec![None; self.links.len()];
        poses[self.root] = Some(Isometry3::identity());
        for link in 0..self.links.len() {
            self.pose_of(link, q, &mut poses);
        }
        poses.into_iter().map(|p| p.expect("every link is below the root")).collect()
    }

    fn pose_of(&self, link: usize, q: &[f64; NUM_JOINTS], poses: &mut Vec<Option<Isometry3<f64>>>) -> Isometry3<f64> {
        if let Some(p) = poses[link] {
            return p;
        }
        let ji = self.links[link].parent_joint.expect("only the root has no parent");
        let j = &self.joints[ji];
        let parent = self.pose_of(j.parent, q, poses);
        let angle = self.joint_slot(ji).map_or(0.0, |s| q[s]);
        let motion = match j.kind {
            JointKind::Revolute | JointKind::Continuous => {
                Isometry3::from_parts(Default::default(), UnitQuaternion::from_axis_angle(&j.axis, angle))
            }
            JointKind::Prismatic => Isometry3::translation(j.axis.x * angle, j.axis.y * angle, j.axis.z * angle),
            _ => Isometry3::identity(),
        };
        let p = parent * j.origin * motion;
        poses[link] = Some(p);
        p
    }

    /// Total mass of all links, kg.
    pub fn total_mass_kg(&self) -> f64 {
        self.links.iter().map(|l| l.mass_kg).sum()
    }

    /// Mass, CoM and composite inertia about the CoM for joint angles `q`.
    pub fn mass_properties(&self, q: &[f64; NUM_JOINTS]) -> MassProperties {
        let poses = self.link_poses(q);
        let total = self.total_mass_kg();
        let com = self
            .links
            .iter()
            .zip(&poses)
            .map(|(l, p)| l.mass_kg * (p * nalgebra::Point3::from(l.com_m)).coords)
            .sum::<Vector3<f64>>()
            / total;
        let mut inertia = Matrix3::zeros();
        for (l, p) in self.links.iter().zip(&poses) {
            let r = p.rotation.to_rotation_matrix();
            let rel = (p * nalgebra::Point3::from(l.com_m)).coords - com;
            inertia += r * l.inertia_kgm2 * r.transpose()
                + l.mass_kg * (Matrix3::identity() * rel.norm_squared() - rel * rel.transpose());
        }
        MassProperties { total_mass_kg: total, com_m: com, inertia_com_kgm2: inertia }
    }
}
