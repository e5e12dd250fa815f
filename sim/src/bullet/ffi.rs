//! The C interface of `shim/bullet_shim.h`.
#![allow(non_camel_case_types)]

use std::os::raw::c_int;

#[repr(C)]
pub struct bs_world {
    _private: [u8; 0],
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct bs_settings {
    pub dt_s: f64,
    pub gravity_z: f64,
    pub solver_iterations: c_int,
    pub contact_erp: f64,
    pub joint_limit_erp: f64,
    pub friction_erp: f64,
    pub linear_slop: f64,
    pub split_impulse: c_int,
    pub residual_threshold: f64,
    pub cone_friction: c_int,
    pub ground_friction: f64,
    pub restitution: f64,
    pub joint_friction_nm: f64,
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct bs_link {
    pub parent: c_int,
    pub fixed: c_int,
    pub mass: f64,
    pub inertia_diag: [f64; 3],
    pub rot_parent_to_this: [f64; 4],
    pub axis: [f64; 3],
    pub parent_com_to_pivot: [f64; 3],
    pub pivot_to_com: [f64; 3],
    pub lower: f64,
    pub upper: f64,
}

pub const BS_BOX: c_int = 0;
pub const BS_SPHERE: c_int = 1;
pub const BS_CYLINDER_Z: c_int = 2;
pub const BS_CAPSULE_Z: c_int = 3;

#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct bs_shape {
    pub link: c_int,
    pub kind: c_int,
    pub dims: [f64; 3],
    pub pos: [f64; 3],
    pub quat: [f64; 4],
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct bs_base_state {
    pub pos: [f64; 3],
    pub quat: [f64; 4],
    pub vel: [f64; 3],
    pub omega: [f64; 3],
}

extern "C" {
    pub fn bs_create(s: *const bs_settings) -> *mut bs_world;
    pub fn bs_destroy(w: *mut bs_world);
    pub fn bs_build(
        w: *mut bs_world,
        base_mass: f64,
        base_inertia: *const f64,
        links: *const bs_link,
        n_links: c_int,
        shapes: *const bs_shape,
        n_shapes: c_int,
        margin: f64,
        friction: f64,
        self_collision: c_int,
    ) -> c_int;
    pub fn bs_set_base(w: *mut bs_world, b: *const bs_base_state);
    pub fn bs_set_joint(w: *mut bs_world, link: c_int, q: f64, dq: f64);
    pub fn bs_finalize_pose(w: *mut bs_world);
    pub fn bs_project_joint_limits(w: *mut bs_world, lower: *const f64, upper: *const f64) -> c_int;
    pub fn bs_set_torques(w: *mut bs_world, tau: *const f64);
    pub fn bs_add_base_force(w: *mut bs_world, f: *const f64);
    pub fn bs_step(w: *mut bs_world);
    pub fn bs_get_base(w: *mut bs_world, out: *mut bs_base_state);
    pub fn bs_get_joints(w: *mut bs_world, q: *mut f64, dq: *mut f64);
    pub fn bs_contacts(w: *mut bs_world, force_world: *mut f64, points: *mut c_int, self_points: *mut c_int) -> f64;
    pub fn bs_set_friction(w: *mut bs_world, friction: f64);
    pub fn bs_add_ground_boxes(w: *mut bs_world, boxes: *const f64, n_boxes: i32, margin: f64) -> i32;
}
