/* A thin C interface over Bullet's Featherstone multibody, for bound's sim.
 * Everything about the robot comes in from Rust (the URDF, through the model
 * crate); this file only builds and steps what it is told. Double precision:
 * compile with BT_USE_DOUBLE_PRECISION and link the -float64 libraries. */
#ifndef BOUND_BULLET_SHIM_H
#define BOUND_BULLET_SHIM_H
#ifdef __cplusplus
extern "C" {
#endif

typedef struct bs_world bs_world;

typedef struct {
    double dt_s;
    double gravity_z;
    int solver_iterations;
    double contact_erp;
    double joint_limit_erp;
    double friction_erp;
    double linear_slop;
    int split_impulse;
    double residual_threshold;
    int cone_friction;
    double ground_friction;
    double restitution;
    double joint_friction_nm;      /* Coulomb friction of every revolute joint (a velocity motor), N m */
} bs_settings;

/* One multibody link, in Bullet's terms (frames are inertial frames). */
typedef struct {
    int parent;                    /* -1: the base */
    int fixed;                     /* 1: fixed joint, 0: revolute */
    double mass;
    double inertia_diag[3];
    double rot_parent_to_this[4];  /* quaternion x y z w */
    double axis[3];                /* joint axis in this link's frame */
    double parent_com_to_pivot[3];
    double pivot_to_com[3];
    double lower, upper;           /* revolute limits; lower > upper for none */
} bs_link;

enum { BS_BOX = 0, BS_SPHERE = 1, BS_CYLINDER_Z = 2, BS_CAPSULE_Z = 3 };

typedef struct {
    int link;          /* -1: the base */
    int kind;          /* BS_* */
    double dims[3];    /* box: half extents; sphere: r; cylinder/capsule: r, half length */
    double pos[3];     /* in the link's inertial frame */
    double quat[4];    /* x y z w */
} bs_shape;

typedef struct {
    double pos[3];     /* base inertial frame in world */
    double quat[4];    /* x y z w */
    double vel[3];
    double omega[3];
} bs_base_state;

bs_world *bs_create(const bs_settings *s);
void bs_destroy(bs_world *w);
/* Builds the robot; returns 0 or a negative error. */
int bs_build(bs_world *w, double base_mass, const double base_inertia[3], const bs_link *links, int n_links,
             const bs_shape *shapes, int n_shapes, double margin, double friction, int self_collision);
void bs_set_base(bs_world *w, const bs_base_state *b);
void bs_set_joint(bs_world *w, int link, double q, double dq);
/* Moves joints that are past their limits back onto them (zeroing velocity
 * that points further out); returns how many moved. */
int bs_project_joint_limits(bs_world *w, const double *lower, const double *upper);
/* Call after setting poses, before stepping. */
void bs_finalize_pose(bs_world *w);
/* tau for every link (ignored for fixed ones); applied to the next step only. */
void bs_set_torques(bs_world *w, const double *tau);
void bs_add_base_force(bs_world *w, const double f_world[3]);
void bs_step(bs_world *w);
void bs_get_base(bs_world *w, bs_base_state *out);
void bs_get_joints(bs_world *w, double *q, double *dq);
/* Per link (index link+1, base at 0): total contact force of the ground on the
 * link, world frame, and the number of contact points; the robot's contact
 * points with itself in *self_points; returns the deepest ground penetration
 * in m (negative distance), 0 if none. */
double bs_contacts(bs_world *w, double *force_world, int *points, int *self_points);
void bs_set_friction(bs_world *w, double friction);
/* Static ground boxes beside the floor plane, 10 numbers each: centre x y z, quaternion
 * x y z w, half extents x y z (world frame); margin as the robot's shapes'. Call once. Returns 0, or a
 * negative error if boxes were added already. */
int bs_add_ground_boxes(bs_world *w, const double *boxes, int n_boxes, double margin);

#ifdef __cplusplus
}
#endif
#endif
