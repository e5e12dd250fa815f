/* A thin C interface over MuJoCo (Debian's libmujoco 2.2.2), for bound's sim.
 * The model comes in as MJCF text that the Rust side writes from the URDF;
 * this file only loads, steps and reads back what it is told. */
#ifndef BOUND_MUJOCO_SHIM_H
#define BOUND_MUJOCO_SHIM_H
#ifdef __cplusplus
extern "C" {
#endif

typedef struct ms_world ms_world;

/* Loads a model from MJCF text (no files). On failure returns NULL with the
 * compiler's message in err. */
ms_world *ms_create(const char *xml, char *err, int err_len);
void ms_destroy(ms_world *w);
const char *ms_version(void);
int ms_nq(const ms_world *w);
int ms_nv(const ms_world *w);
int ms_ngeom(const ms_world *w);
/* Address of a joint's first qpos and first dof by name; returns -1 if there is none. */
int ms_joint_address(const ms_world *w, const char *name, int *qpos_adr, int *dof_adr);
/* Geom and body ids by name, -1 if none. */
int ms_geom(const ms_world *w, const char *name);
int ms_body(const ms_world *w, const char *name);
/* Sets the whole state (nq positions, nv velocities) and runs mj_forward; with
 * fresh, first resets the data (time, warm starts), as a new world. */
void ms_set_state(ms_world *w, const double *qpos, const double *qvel, int fresh);
void ms_get_state(const ms_world *w, double *qpos, double *qvel);
/* Applies nv generalised forces and a world force on a body's CoM for one mj_step. */
void ms_step(ms_world *w, const double *qfrc, int body, const double f_world[3]);
/* A geom's centre in world, as of the last ms_kinematics. */
/* Positions of bodies and geoms for the current qpos, into scratch data that
 * ms_geom_position reads (the world's own data is left as it was). After mj_step the
 * world's positions are still those of the step's start: mj_step computes them before
 * it integrates. */
void ms_kinematics(ms_world *w);
void ms_geom_position(const ms_world *w, int geom, double pos[3]);
/* Contacts with the ground (geoms of the world and of bodies welded to it: the floor and the terrain): for each
 * contact, the robot geom's slot (slot_of_geom[g], -1 for none) gets the ground's force on it (world frame)
 * and one point. Force on geoms without a slot adds to *other_n (its norm).
 * Returns the deepest penetration, m (0 if none). */
double ms_contacts(const ms_world *w, const int *slot_of_geom, int n_slots, double *force_world,
                   int *points, double *other_n, int *self_points);
/* Sliding friction of every geom (torsional and rolling stay). */
void ms_set_friction(ms_world *w, double mu);

#ifdef __cplusplus
}
#endif
#endif
