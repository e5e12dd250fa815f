//! The A1 in MuJoCo (Debian's libmujoco 2.2.2): MJCF written from the URDF
//! ([`mjcf`]), loaded and stepped through a small C shim
//! (`sim/shim/mujoco_shim.c`). Settings in `[sim.mujoco]`, facts in mujoco.md.

mod ffi;
pub mod mjcf;

use crate::engine::{Engine, Physics, Reading};
use crate::terrain::Terrain;
use crate::SimConfig;
use bound_model::{Leg, Robot, NUM_JOINTS};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use std::ffi::{CStr, CString};

/// Size of the buffer for MuJoCo's compiler messages.
const ERROR_LEN: usize = 1000;

/// An owned MuJoCo model and data.
struct World(*mut ffi::ms_world);

// SAFETY: the model and data are used from one thread at a time (they move
// with `Sim`); MuJoCo keeps no thread-local state between calls on them.
unsafe impl Send for World {}

impl Drop for World {
    fn drop(&mut self) {
        // SAFETY: created by ms_create, destroyed once.
        unsafe { ffi::ms_destroy(self.0) };
    }
}

/// MuJoCo's version string, e.g. "2.2.2".
pub fn version() -> String {
    // SAFETY: MuJoCo returns a static NUL-terminated string.
    unsafe { CStr::from_ptr(ffi::ms_version()) }.to_string_lossy().into_owned()
}

/// MuJoCo holding the robot, in the stack's joint order.
pub struct MujocoPhysics {
    world: World,
    /// qpos and dof address of each of the 12 joints.
    joint_qpos: [usize; NUM_JOINTS],
    joint_dof: [usize; NUM_JOINTS],
    trunk_body: i32,
    foot_geoms: [i32; 4],
    /// Slot of each geom in the contact readout (the four feet), -1 for the rest.
    slot_of_geom: Vec<i32>,
    qpos: Vec<f64>,
    qvel: Vec<f64>,
    qfrc: Vec<f64>,
}

fn c_name(name: &str) -> CString {
    CString::new(name).expect("URDF names have no NUL")
}

impl MujocoPhysics {
    pub fn new(cfg: &SimConfig, robot: &Robot, terrain: &Terrain) -> Result<MujocoPhysics, String> {
        let xml = mjcf::write(robot, cfg, terrain)?;
        let text = CString::new(xml).map_err(|_| "the MJCF has a NUL byte".to_string())?;
        let mut err = vec![0u8; ERROR_LEN];
        // SAFETY: text is NUL-terminated; err has ERROR_LEN bytes.
        let ptr = unsafe { ffi::ms_create(text.as_ptr(), err.as_mut_ptr().cast(), ERROR_LEN as i32) };
        if ptr.is_null() {
            let msg = CStr::from_bytes_until_nul(&err).map(|m| m.to_string_lossy().into_owned()).unwrap_or_default();
            return Err(format!("MuJoCo rejected the model written from the URDF: {msg}"));
        }
        let world = World(ptr);
        // SAFETY: a valid world for all the look-ups below; names are NUL-terminated.
        let (nq, nv, ngeom) = unsafe { (ffi::ms_nq(ptr), ffi::ms_nv(ptr), ffi::ms_ngeom(ptr)) };
        let (mut joint_qpos, mut joint_dof) = ([0; NUM_JOINTS], [0; NUM_JOINTS]);
        for leg in Leg::ALL {
            for (k, &ji) in robot.leg(leg).joints.iter().enumerate() {
                let name = &robot.joints[ji].name;
                let (mut qa, mut da) = (0, 0);
                if unsafe { ffi::ms_joint_address(ptr, c_name(name).as_ptr(), &mut qa, &mut da) } < 0 {
                    return Err(format!("MuJoCo's model has no joint '{name}'"));
                }
                joint_qpos[leg.index() * 3 + k] = qa as usize;
                joint_dof[leg.index() * 3 + k] = da as usize;
            }
        }
        let trunk_body = unsafe { ffi::ms_body(ptr, c_name(&robot.links[robot.root].name).as_ptr()) };
        let mut foot_geoms = [0; 4];
        let mut slot_of_geom = vec![-1; ngeom as usize];
        for leg in Leg::ALL {
            let g = unsafe { ffi::ms_geom(ptr, c_name(&mjcf::foot_geom(leg)).as_ptr()) };
            if g < 0 {
                return Err(format!("the {leg} foot link has no collision shape for MuJoCo to touch the ground with"));
            }
            foot_geoms[leg.index()] = g;
            slot_of_geom[g as usize] = leg.index() as i32;
        }
        let (nq, nv) = (nq as usize, nv as usize);
        Ok(MujocoPhysics {
            world,
            joint_qpos,
            joint_dof,
            trunk_body,
            foot_geoms,
            slot_of_geom,
            qpos: vec![0.0; nq],
            qvel: vec![0.0; nv],
            qfrc: vec![0.0; nv],
        })
    }

    fn pull(&mut self) {
        // SAFETY: the buffers have nq and nv entries.
        unsafe { ffi::ms_get_state(self.world.0, self.qpos.as_mut_ptr(), self.qvel.as_mut_ptr()) };
    }

    fn push(&mut self, fresh: bool) {
        // SAFETY: the buffers have nq and nv entries.
        unsafe { ffi::ms_set_state(self.world.0, self.qpos.as_ptr(), self.qvel.as_ptr(), i32::from(fresh)) };
    }
}

impl Physics for MujocoPhysics {
    fn engine(&self) -> Engine {
        Engine::Mujoco
    }

    fn reset(&mut self, trunk_world: &Isometry3<f64>, q_rad: &[f64; NUM_JOINTS]) -> Result<(), String> {
        self.qpos.iter_mut().for_each(|x| *x = 0.0);
        self.qvel.iter_mut().for_each(|x| *x = 0.0);
        let (t, r) = (trunk_world.translation.vector, trunk_world.rotation);
        // The free joint comes first: position, then the quaternion w x y z.
        self.qpos[..7].copy_from_slice(&[t.x, t.y, t.z, r.w, r.i, r.j, r.k]);
        for i in 0..NUM_JOINTS {
            self.qpos[self.joint_qpos[i]] = q_rad[i];
        }
        self.push(true);
        Ok(())
    }

    fn step(&mut self, tau_nm: &[f64; NUM_JOINTS], push_world_n: &Vector3<f64>) {
        self.qfrc.iter_mut().for_each(|x| *x = 0.0);
        for i in 0..NUM_JOINTS {
            self.qfrc[self.joint_dof[i]] = tau_nm[i];
        }
        let f = [push_world_n.x, push_world_n.y, push_world_n.z];
        // SAFETY: qfrc has nv entries, f has 3; the body id is the model's.
        unsafe { ffi::ms_step(self.world.0, self.qfrc.as_ptr(), self.trunk_body, f.as_ptr()) };
    }

    /// MuJoCo's limit constraints push a joint back (`[sim.mujoco] limit_solref`), so
    /// nothing is moved here. Moving joints back by hand fought MuJoCo's soft contact: a
    /// lying robot's shins sank 4.6 cm into the floor while its calves were held on the stop.
    fn hold_joint_stops(&mut self, _limits_rad: &[(f64, f64); NUM_JOINTS]) -> usize {
        0
    }

    fn read(&mut self) -> Reading {
        self.pull();
        let mut r = Reading::default();
        let p = &self.qpos;
        let rot = UnitQuaternion::from_quaternion(Quaternion::new(p[3], p[4], p[5], p[6]));
        r.trunk_world = Isometry3::from_parts(Translation3::new(p[0], p[1], p[2]), rot);
        // The free joint's velocity: the body origin's, world frame; angular, body frame.
        r.v_trunk_world_mps = Vector3::new(self.qvel[0], self.qvel[1], self.qvel[2]);
        r.omega_world_radps = rot * Vector3::new(self.qvel[3], self.qvel[4], self.qvel[5]);
        for i in 0..NUM_JOINTS {
            r.q_rad[i] = self.qpos[self.joint_qpos[i]];
            r.dq_radps[i] = self.qvel[self.joint_dof[i]];
        }
        let (mut force, mut points, mut other, mut self_points) = ([0.0f64; 12], [0i32; 4], 0.0, 0);
        // SAFETY: slot_of_geom has ngeom entries; force 3 x 4, points 4.
        r.max_penetration_m = unsafe {
            ffi::ms_contacts(
                self.world.0,
                self.slot_of_geom.as_ptr(),
                4,
                force.as_mut_ptr(),
                points.as_mut_ptr(),
                &mut other,
                &mut self_points,
            )
        };
        r.self_contact_points = self_points;
        // The contacts above acted over the last step, from its start; the feet are read
        // where the step left them, with the trunk and joints (mj_step computes positions
        // before it integrates: read without this, the feet lag the joints by one step).
        // SAFETY: a valid world.
        unsafe { ffi::ms_kinematics(self.world.0) };
        for leg in Leg::ALL {
            let i = leg.index();
            r.f_foot_world_n[i] = Vector3::new(force[3 * i], force[3 * i + 1], force[3 * i + 2]);
            r.foot_points[i] = points[i];
            let mut pos = [0.0; 3];
            // SAFETY: a geom id of the model; pos has 3 entries.
            unsafe { ffi::ms_geom_position(self.world.0, self.foot_geoms[i], pos.as_mut_ptr()) };
            r.p_foot_world_m[i] = Vector3::from(pos);
        }
        r.non_foot_contact_n = other;
        r
    }

    fn set_friction(&mut self, mu: f64) {
        // SAFETY: a valid world.
        unsafe { ffi::ms_set_friction(self.world.0, mu) };
    }
}
