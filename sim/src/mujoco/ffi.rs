//! The C interface of `shim/mujoco_shim.h`.
#![allow(non_camel_case_types)]

use std::os::raw::{c_char, c_int};

#[repr(C)]
pub struct ms_world {
    _private: [u8; 0],
}

extern "C" {
    pub fn ms_create(xml: *const c_char, err: *mut c_char, err_len: c_int) -> *mut ms_world;
    pub fn ms_destroy(w: *mut ms_world);
    pub fn ms_version() -> *const c_char;
    pub fn ms_nq(w: *const ms_world) -> c_int;
    pub fn ms_nv(w: *const ms_world) -> c_int;
    pub fn ms_ngeom(w: *const ms_world) -> c_int;
    pub fn ms_joint_address(
        w: *const ms_world,
        name: *const c_char,
        qpos_adr: *mut c_int,
        dof_adr: *mut c_int,
    ) -> c_int;
    pub fn ms_geom(w: *const ms_world, name: *const c_char) -> c_int;
    pub fn ms_body(w: *const ms_world, name: *const c_char) -> c_int;
    pub fn ms_set_state(w: *mut ms_world, qpos: *const f64, qvel: *const f64, fresh: c_int);
    pub fn ms_get_state(w: *const ms_world, qpos: *mut f64, qvel: *mut f64);
    pub fn ms_step(w: *mut ms_world, qfrc: *const f64, body: c_int, f_world: *const f64);
    pub fn ms_kinematics(w: *mut ms_world);
    pub fn ms_geom_position(w: *const ms_world, geom: c_int, pos: *mut f64);
    pub fn ms_contacts(
        w: *const ms_world,
        slot_of_geom: *const c_int,
        n_slots: c_int,
        force_world: *mut f64,
        points: *mut c_int,
        other_n: *mut f64,
        self_points: *mut c_int,
    ) -> f64;
    pub fn ms_set_friction(w: *mut ms_world, mu: f64);
}
