/* See mujoco_shim.h. */
#include "mujoco_shim.h"

#include <mujoco/mujoco.h>
#include <stdlib.h>
#include <string.h>

struct ms_world {
    mjModel *m;
    mjData *d;
    /* Scratch data for positions at the current qpos (ms_kinematics), so that reading
     * them leaves d exactly as mj_step left it. */
    mjData *k;
};

static const char *MODEL_FILE = "bound_a1.xml";

ms_world *ms_create(const char *xml, char *err, int err_len) {
    /* The VFS is large (fixed arrays): keep it off the stack. */
    mjVFS *vfs = (mjVFS *)malloc(sizeof(mjVFS));
    if (!vfs) return NULL;
    mj_defaultVFS(vfs);
    int len = (int)strlen(xml);
    if (mj_makeEmptyFileVFS(vfs, MODEL_FILE, len) != 0) {
        strncpy(err, "MuJoCo's virtual file system refused the model text", err_len - 1);
        free(vfs);
        return NULL;
    }
    int slot = mj_findFileVFS(vfs, MODEL_FILE);
    memcpy(vfs->filedata[slot], xml, len);
    mjModel *m = mj_loadXML(MODEL_FILE, vfs, err, err_len);
    mj_deleteVFS(vfs);
    free(vfs);
    if (!m) return NULL;
    mjData *d = mj_makeData(m);
    if (!d) {
        mj_deleteModel(m);
        strncpy(err, "mj_makeData failed", err_len - 1);
        return NULL;
    }
    mjData *k = mj_makeData(m);
    if (!k) {
        mj_deleteData(d);
        mj_deleteModel(m);
        strncpy(err, "mj_makeData failed", err_len - 1);
        return NULL;
    }
    ms_world *w = (ms_world *)malloc(sizeof(ms_world));
    w->m = m;
    w->d = d;
    w->k = k;
    mj_forward(m, d);
    ms_kinematics(w);
    return w;
}

void ms_destroy(ms_world *w) {
    if (!w) return;
    mj_deleteData(w->d);
    mj_deleteData(w->k);
    mj_deleteModel(w->m);
    free(w);
}

const char *ms_version(void) { return mj_versionString(); }
int ms_nq(const ms_world *w) { return w->m->nq; }
int ms_nv(const ms_world *w) { return w->m->nv; }
int ms_ngeom(const ms_world *w) { return w->m->ngeom; }

int ms_joint_address(const ms_world *w, const char *name, int *qpos_adr, int *dof_adr) {
    int id = mj_name2id(w->m, mjOBJ_JOINT, name);
    if (id < 0) return -1;
    *qpos_adr = w->m->jnt_qposadr[id];
    *dof_adr = w->m->jnt_dofadr[id];
    return id;
}

int ms_geom(const ms_world *w, const char *name) { return mj_name2id(w->m, mjOBJ_GEOM, name); }
int ms_body(const ms_world *w, const char *name) { return mj_name2id(w->m, mjOBJ_BODY, name); }

void ms_set_state(ms_world *w, const double *qpos, const double *qvel, int fresh) {
    if (fresh) mj_resetData(w->m, w->d);
    memcpy(w->d->qpos, qpos, sizeof(mjtNum) * w->m->nq);
    memcpy(w->d->qvel, qvel, sizeof(mjtNum) * w->m->nv);
    mj_forward(w->m, w->d);
}

void ms_get_state(const ms_world *w, double *qpos, double *qvel) {
    memcpy(qpos, w->d->qpos, sizeof(mjtNum) * w->m->nq);
    memcpy(qvel, w->d->qvel, sizeof(mjtNum) * w->m->nv);
}

void ms_step(ms_world *w, const double *qfrc, int body, const double f_world[3]) {
    memcpy(w->d->qfrc_applied, qfrc, sizeof(mjtNum) * w->m->nv);
    mju_zero(w->d->xfrc_applied, 6 * w->m->nbody);
    if (body >= 0)
        for (int k = 0; k < 3; k++) w->d->xfrc_applied[6 * body + k] = f_world[k];
    mj_step(w->m, w->d);
}

void ms_kinematics(ms_world *w) {
    mju_copy(w->k->qpos, w->d->qpos, w->m->nq);
    mj_kinematics(w->m, w->k);
}

void ms_geom_position(const ms_world *w, int geom, double pos[3]) {
    for (int k = 0; k < 3; k++) pos[k] = w->k->geom_xpos[3 * geom + k];
}

double ms_contacts(const ms_world *w, const int *slot_of_geom, int n_slots, double *force_world,
                   int *points, double *other_n, int *self_points) {
    for (int i = 0; i < 3 * n_slots; i++) force_world[i] = 0;
    for (int i = 0; i < n_slots; i++) points[i] = 0;
    *other_n = 0;
    *self_points = 0;
    double deepest = 0;
    for (int i = 0; i < w->d->ncon; i++) {
        const mjContact *c = &w->d->contact[i];
        int other;
        double sign;
        /* The contact frame's first row is the normal from geom1 to geom2; the
         * force mj_contactForce gives acts on geom2 (and its opposite on geom1). */
        /* The ground: geoms of the world and of bodies welded to it (the terrain's). */
        const int ground1 = w->m->body_weldid[w->m->geom_bodyid[c->geom1]] == 0;
        const int ground2 = w->m->body_weldid[w->m->geom_bodyid[c->geom2]] == 0;
        if (ground1) {
            other = c->geom2;
            sign = 1.0;
        } else if (ground2) {
            other = c->geom1;
            sign = -1.0;
        } else {
            /* Two robot geoms: legs meeting. */
            if (c->dist <= 0) *self_points += 1;
            continue;
        }
        mjtNum local[6], world[3];
        mj_contactForce(w->m, w->d, i, local);
        /* world = frame^T * local force (the frame's rows are the contact axes). */
        mju_mulMatTVec(world, c->frame, local, 3, 3);
        int slot = other < w->m->ngeom ? slot_of_geom[other] : -1;
        if (slot >= 0 && slot < n_slots) {
            for (int k = 0; k < 3; k++) force_world[3 * slot + k] += sign * world[k];
            points[slot] += 1;
        } else {
            *other_n += mju_norm3(world);
        }
        if (c->dist < deepest) deepest = c->dist;
    }
    return -deepest;
}

void ms_set_friction(ms_world *w, double mu) {
    for (int g = 0; g < w->m->ngeom; g++) w->m->geom_friction[3 * g] = mu;
}
