//! A safe owner of one Bullet world with the robot in it.

use super::description::Description;
use super::ffi::*;
use crate::terrain::{GroundBox, Terrain};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};

/// Base state in Bullet's terms: the base inertial frame in world.
#[derive(Debug, Clone, Copy)]
pub struct BaseState {
    pub pose: Isometry3<f64>,
    pub vel: Vector3<f64>,
    pub omega: Vector3<f64>,
}

/// Contact forces of one step: per Bullet link (base first), world frame.
#[derive(Debug, Clone)]
pub struct Contacts {
    pub force_world_n: Vec<Vector3<f64>>,
    pub points: Vec<i32>,
    /// Deepest penetration this step, m (0 if none).
    pub max_penetration_m: f64,
    /// Contact points of the robot with itself (legs meeting).
    pub self_points: i32,
}

pub struct World {
    ptr: *mut bs_world,
    n_links: usize,
    torques: Vec<f64>,
    force_buf: Vec<f64>,
    points_buf: Vec<i32>,
}

// SAFETY: the world is used from one thread at a time (it moves with `Sim`);
// Bullet keeps no thread-local state for a single-threaded world.
unsafe impl Send for World {}

impl Drop for World {
    fn drop(&mut self) {
        // SAFETY: ptr came from bs_create and is destroyed once.
        unsafe { bs_destroy(self.ptr) };
    }
}

/// A ground box as the shim takes it: centre, quaternion (x y z w), half extents.
fn box_numbers(b: &GroundBox) -> [f64; 10] {
    let (t, r, h) = (b.pose_world.translation.vector, b.pose_world.rotation, b.half_m);
    [t.x, t.y, t.z, r.i, r.j, r.k, r.w, h.x, h.y, h.z]
}

fn quat(q: &[f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]))
}

impl World {
    pub fn new(
        settings: &bs_settings,
        d: &Description,
        margin: f64,
        friction: f64,
        self_collision: bool,
        terrain: &Terrain,
    ) -> Result<World, String> {
        // SAFETY: settings is a valid struct; the pointer is checked.
        let ptr = unsafe { bs_create(settings) };
        if ptr.is_null() {
            return Err("Bullet could not create a world".into());
        }
        let n_links = d.links.len();
        let world = World {
            ptr,
            n_links,
            torques: vec![0.0; n_links],
            force_buf: vec![0.0; 3 * (n_links + 1)],
            points_buf: vec![0; n_links + 1],
        };
        // SAFETY: the arrays live for the call and have the lengths passed.
        let rc = unsafe {
            bs_build(
                ptr,
                d.base_mass_kg,
                d.base_inertia_diag.as_ptr(),
                d.links.as_ptr(),
                n_links as i32,
                d.shapes.as_ptr(),
                d.shapes.len() as i32,
                margin,
                friction,
                i32::from(self_collision),
            )
        };
        if rc != 0 {
            return Err(format!("Bullet rejected the robot description (error {rc})"));
        }
        let boxes: Vec<f64> = terrain.boxes().iter().flat_map(box_numbers).collect();
        // SAFETY: boxes holds 10 numbers per box.
        let rc = unsafe { bs_add_ground_boxes(ptr, boxes.as_ptr(), terrain.boxes().len() as i32, margin) };
        if rc != 0 {
            return Err(format!("Bullet rejected the terrain (error {rc})"));
        }
        Ok(world)
    }

    /// Sets the base and joint states, then updates kinematics and colliders.
    pub fn set_state(&mut self, base: &BaseState, q: &[f64], dq: &[f64]) {
        let r = base.pose.rotation;
        let b = bs_base_state {
            pos: [base.pose.translation.x, base.pose.translation.y, base.pose.translation.z],
            quat: [r.i, r.j, r.k, r.w],
            vel: [base.vel.x, base.vel.y, base.vel.z],
            omega: [base.omega.x, base.omega.y, base.omega.z],
        };
        // SAFETY: valid world and link indices below n_links.
        unsafe {
            bs_set_base(self.ptr, &b);
            for i in 0..self.n_links {
                bs_set_joint(self.ptr, i as i32, q[i], dq[i]);
            }
            bs_finalize_pose(self.ptr);
        }
    }

    /// Applies per-link joint torques and a base force, then steps once.
    pub fn step(&mut self, torques: &[f64], base_force_world: &Vector3<f64>) {
        self.torques.copy_from_slice(torques);
        let f = [base_force_world.x, base_force_world.y, base_force_world.z];
        // SAFETY: torques has n_links entries; f has 3.
        unsafe {
            bs_set_torques(self.ptr, self.torques.as_ptr());
            if f != [0.0; 3] {
                bs_add_base_force(self.ptr, f.as_ptr());
            }
            bs_step(self.ptr);
        }
    }

    /// Puts joints past their limits back on them; returns how many moved.
    pub fn project_joint_limits(&mut self, lower: &[f64], upper: &[f64]) -> usize {
        // SAFETY: both slices have one entry per link.
        unsafe { bs_project_joint_limits(self.ptr, lower.as_ptr(), upper.as_ptr()) as usize }
    }

    pub fn base(&self) -> BaseState {
        let mut b = bs_base_state::default();
        // SAFETY: valid world, out-pointer to a local.
        unsafe { bs_get_base(self.ptr, &mut b) };
        BaseState {
            pose: Isometry3::from_parts(Translation3::new(b.pos[0], b.pos[1], b.pos[2]), quat(&b.quat)),
            vel: Vector3::from(b.vel),
            omega: Vector3::from(b.omega),
        }
    }

    /// Joint positions and velocities of every link (0 for fixed ones).
    pub fn joints(&self, q: &mut [f64], dq: &mut [f64]) {
        assert!(q.len() == self.n_links && dq.len() == self.n_links);
        // SAFETY: both buffers have n_links entries.
        unsafe { bs_get_joints(self.ptr, q.as_mut_ptr(), dq.as_mut_ptr()) };
    }

    pub fn contacts(&mut self) -> Contacts {
        // SAFETY: buffers sized for n_links + 1 slots.
        let mut self_points = 0;
        let pen = unsafe {
            bs_contacts(self.ptr, self.force_buf.as_mut_ptr(), self.points_buf.as_mut_ptr(), &mut self_points)
        };
        Contacts {
            force_world_n: self.force_buf.chunks(3).map(|c| Vector3::new(c[0], c[1], c[2])).collect(),
            points: self.points_buf.clone(),
            max_penetration_m: pen,
            self_points,
        }
    }

    pub fn set_friction(&mut self, friction: f64) {
        // SAFETY: valid world.
        unsafe { bs_set_friction(self.ptr, friction) };
    }
}
