//! The A1 in Bullet: a Featherstone multibody built from the URDF through a
//! small C++ shim (`sim/shim/bullet_shim.cpp`), settings from bullet.md.

mod description;
mod ffi;
mod world;

pub use description::Description;

use crate::engine::{Engine, Physics, Reading};
use crate::terrain::Terrain;
use crate::SimConfig;
use bound_model::{Leg, Robot, NUM_JOINTS};
use nalgebra::{Isometry3, Point3, Vector3};
use world::{BaseState, World};

/// Bullet holding the robot, in the stack's joint order.
pub struct BulletPhysics {
    settings: ffi::bs_settings,
    margin_m: f64,
    self_collision: bool,
    friction: f64,
    desc: Description,
    terrain: Terrain,
    /// The description it was built from: the feet's positions come from its kinematics.
    robot: Robot,
    world: World,
    /// Per Bullet link (fixed links included).
    link_q: Vec<f64>,
    link_dq: Vec<f64>,
    link_tau: Vec<f64>,
    link_lower: Vec<f64>,
    link_upper: Vec<f64>,
}

impl BulletPhysics {
    pub fn new(cfg: &SimConfig, robot: &Robot, terrain: &Terrain) -> Result<BulletPhysics, String> {
        let desc = Description::from_robot(robot, cfg.armature_kgm2)?;
        let settings = ffi::bs_settings {
            dt_s: cfg.dt_s,
            gravity_z: -cfg.gravity_mps2,
            solver_iterations: cfg.solver_iterations,
            contact_erp: cfg.contact_erp,
            joint_limit_erp: cfg.joint_limit_erp,
            friction_erp: cfg.friction_erp,
            linear_slop: cfg.linear_slop,
            split_impulse: i32::from(cfg.split_impulse),
            residual_threshold: cfg.residual_threshold,
            cone_friction: i32::from(cfg.cone_friction),
            ground_friction: 1.0,
            restitution: cfg.restitution,
            joint_friction_nm: cfg.joint_friction_nm,
        };
        let world = World::new(&settings, &desc, cfg.collision_margin_m, cfg.friction, cfg.self_collision, terrain)?;
        let n = desc.links.len();
        let (mut link_lower, mut link_upper) = (vec![1.0; n], vec![-1.0; n]);
        for (i, &l) in desc.joint_link.iter().enumerate() {
            (link_lower[l], link_upper[l]) = desc.limits_rad[i];
        }
        Ok(BulletPhysics {
            settings,
            margin_m: cfg.collision_margin_m,
            self_collision: cfg.self_collision,
            friction: cfg.friction,
            robot: robot.clone(),
            desc,
            terrain: terrain.clone(),
            world,
            link_q: vec![0.0; n],
            link_dq: vec![0.0; n],
            link_tau: vec![0.0; n],
            link_lower,
            link_upper,
        })
    }
}

impl Physics for BulletPhysics {
    fn engine(&self) -> Engine {
        Engine::Bullet
    }

    fn reset(&mut self, trunk_world: &Isometry3<f64>, q_rad: &[f64; NUM_JOINTS]) -> Result<(), String> {
        self.world =
            World::new(&self.settings, &self.desc, self.margin_m, self.friction, self.self_collision, &self.terrain)?;
        self.link_q.iter_mut().for_each(|q| *q = 0.0);
        for (i, &l) in self.desc.joint_link.iter().enumerate() {
            self.link_q[l] = q_rad[i];
        }
        let base =
            BaseState { pose: trunk_world * self.desc.base_inertial, vel: Vector3::zeros(), omega: Vector3::zeros() };
        self.world.set_state(&base, &self.link_q, &vec![0.0; self.link_q.len()]);
        Ok(())
    }

    fn step(&mut self, tau_nm: &[f64; NUM_JOINTS], push_world_n: &Vector3<f64>) {
        self.link_tau.iter_mut().for_each(|t| *t = 0.0);
        for (i, &l) in self.desc.joint_link.iter().enumerate() {
            self.link_tau[l] = tau_nm[i];
        }
        self.world.step(&self.link_tau, push_world_n);
    }

    fn hold_joint_stops(&mut self, _limits_rad: &[(f64, f64); NUM_JOINTS]) -> usize {
        // The description's limits are the URDF's, the same as the caller's.
        self.world.project_joint_limits(&self.link_lower, &self.link_upper)
    }

    fn read(&mut self) -> Reading {
        self.world.joints(&mut self.link_q, &mut self.link_dq);
        let mut r = Reading::default();
        for (i, &l) in self.desc.joint_link.iter().enumerate() {
            r.q_rad[i] = self.link_q[l];
            r.dq_radps[i] = self.link_dq[l];
        }
        let base = self.world.base();
        r.trunk_world = base.pose * self.desc.base_inertial.inverse();
        let arm = r.trunk_world.translation.vector - base.pose.translation.vector;
        r.v_trunk_world_mps = base.vel + base.omega.cross(&arm);
        r.omega_world_radps = base.omega;
        let contacts = self.world.contacts();
        let mut foot_slots = [0; 4];
        for leg in Leg::ALL {
            let slot = self.desc.foot_link[leg.index()] + 1;
            foot_slots[leg.index()] = slot;
            r.f_foot_world_n[leg.index()] = contacts.force_world_n[slot];
            r.foot_points[leg.index()] = contacts.points[slot];
            // From the joints as the step left them. Bullet's cached link poses lag them
            // through a touchdown: the step that lands a foot turns its joints, but the
            // foot link's pose still moves on at its speed before the impact.
            let i = 3 * leg.index();
            let q = [r.q_rad[i], r.q_rad[i + 1], r.q_rad[i + 2]];
            r.p_foot_world_m[leg.index()] = (r.trunk_world * Point3::from(self.robot.foot_position(leg, q))).coords;
        }
        r.non_foot_contact_n = contacts
            .force_world_n
            .iter()
            .enumerate()
            .filter(|(i, _)| !foot_slots.contains(i))
            .map(|(_, f)| f.norm())
            .sum();
        r.max_penetration_m = contacts.max_penetration_m;
        r.self_contact_points = contacts.self_points;
        r
    }

    fn set_friction(&mut self, mu: f64) {
        self.friction = mu;
        self.world.set_friction(mu);
    }
}
