// See bullet_shim.h. Settings follow shared/design/bullet.md.
#include "bullet_shim.h"

#include <btBulletDynamicsCommon.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointMotor.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>

#include <memory>
#include <vector>

struct bs_world {
    bs_settings settings;
    std::unique_ptr<btDefaultCollisionConfiguration> config;
    std::unique_ptr<btCollisionDispatcher> dispatcher;
    std::unique_ptr<btDbvtBroadphase> broadphase;
    std::unique_ptr<btMultiBodyConstraintSolver> solver;
    std::unique_ptr<btMultiBodyDynamicsWorld> world;
    std::unique_ptr<btStaticPlaneShape> ground_shape;
    std::unique_ptr<btRigidBody> ground;
    /* The terrain's boxes: one static body of a compound shape (none on flat ground). */
    std::vector<std::unique_ptr<btBoxShape>> terrain_boxes;
    std::unique_ptr<btCompoundShape> terrain_shape;
    std::unique_ptr<btRigidBody> terrain;
    btMultiBody *body = nullptr;
    std::vector<std::unique_ptr<btCollisionShape>> shapes;
    std::vector<std::unique_ptr<btMultiBodyLinkCollider>> colliders;
    std::vector<std::unique_ptr<btMultiBodyJointLimitConstraint>> limits;
    std::vector<std::unique_ptr<btMultiBodyJointMotor>> frictions;
    std::vector<int> fixed;
};

extern "C" void bs_finalize_pose(bs_world *w);

static btVector3 v3(const double *v) { return btVector3(v[0], v[1], v[2]); }
static btQuaternion q4(const double *q) { return btQuaternion(q[0], q[1], q[2], q[3]); }
static void put3(const btVector3 &v, double *out) { out[0] = v.x(); out[1] = v.y(); out[2] = v.z(); }
static void put4(const btQuaternion &q, double *out) { out[0] = q.x(); out[1] = q.y(); out[2] = q.z(); out[3] = q.w(); }

extern "C" bs_world *bs_create(const bs_settings *s) {
    auto *w = new bs_world();
    w->settings = *s;
    w->config.reset(new btDefaultCollisionConfiguration());
    w->dispatcher.reset(new btCollisionDispatcher(w->config.get()));
    w->broadphase.reset(new btDbvtBroadphase());
    w->solver.reset(new btMultiBodyConstraintSolver());
    w->world.reset(new btMultiBodyDynamicsWorld(w->dispatcher.get(), w->broadphase.get(), w->solver.get(), w->config.get()));
    w->world->setGravity(btVector3(0, 0, s->gravity_z));
    btContactSolverInfo &info = w->world->getSolverInfo();
    info.m_numIterations = s->solver_iterations;
    info.m_erp2 = s->contact_erp;
    info.m_erp = s->joint_limit_erp;
    info.m_frictionERP = s->friction_erp;
    info.m_linearSlop = s->linear_slop;
    info.m_splitImpulse = s->split_impulse;
    info.m_leastSquaresResidualThreshold = s->residual_threshold;
    info.m_restitution = s->restitution;
    info.m_solverMode = SOLVER_USE_WARMSTARTING | SOLVER_USE_2_FRICTION_DIRECTIONS;
    if (!s->cone_friction) info.m_solverMode |= SOLVER_DISABLE_IMPLICIT_CONE_FRICTION;
    w->ground_shape.reset(new btStaticPlaneShape(btVector3(0, 0, 1), 0));
    btRigidBody::btRigidBodyConstructionInfo ci(0, nullptr, w->ground_shape.get());
    w->ground.reset(new btRigidBody(ci));
    w->ground->setFriction(s->ground_friction);
    w->ground->setRestitution(s->restitution);
    w->world->addRigidBody(w->ground.get());
    return w;
}

extern "C" void bs_destroy(bs_world *w) {
    if (!w) return;
    for (auto &c : w->limits) w->world->removeMultiBodyConstraint(c.get());
    for (auto &c : w->frictions) w->world->removeMultiBodyConstraint(c.get());
    for (auto &c : w->colliders) w->world->removeCollisionObject(c.get());
    if (w->body) {
        w->world->removeMultiBody(w->body);
        delete w->body;
    }
    w->world->removeRigidBody(w->ground.get());
    if (w->terrain) w->world->removeRigidBody(w->terrain.get());
    w->limits.clear();
    w->frictions.clear();
    w->colliders.clear();
    w->world.reset();
    delete w;
}

static btCollisionShape *make_shape(const bs_shape &s) {
    switch (s.kind) {
    case BS_BOX: return new btBoxShape(btVector3(s.dims[0], s.dims[1], s.dims[2]));
    case BS_SPHERE: return new btSphereShape(s.dims[0]);
    case BS_CYLINDER_Z: return new btCylinderShapeZ(btVector3(s.dims[0], s.dims[0], s.dims[1]));
    case BS_CAPSULE_Z: return new btCapsuleShapeZ(s.dims[0], 2 * s.dims[1]);
    default: return nullptr;
    }
}

extern "C" int bs_build(bs_world *w, double base_mass, const double base_inertia[3], const bs_link *links, int n_links,
                        const bs_shape *shapes, int n_shapes, double margin, double friction, int self_collision) {
    if (w->body) return -1;
    auto *mb = new btMultiBody(n_links, base_mass, v3(base_inertia), false, false);
    mb->setLinearDamping(0);
    mb->setAngularDamping(0);
    mb->setMaxCoordinateVelocity(1000);
    mb->setMaxAppliedImpulse(1e6);
    w->fixed.assign(n_links, 0);
    for (int i = 0; i < n_links; i++) {
        const bs_link &l = links[i];
        if (l.parent >= i) { delete mb; return -2; }
        if (l.fixed) {
            mb->setupFixed(i, l.mass, v3(l.inertia_diag), l.parent, q4(l.rot_parent_to_this), v3(l.parent_com_to_pivot),
                           v3(l.pivot_to_com), true);
            w->fixed[i] = 1;
        } else {
            mb->setupRevolute(i, l.mass, v3(l.inertia_diag), l.parent, q4(l.rot_parent_to_this), v3(l.axis),
                              v3(l.parent_com_to_pivot), v3(l.pivot_to_com), true);
        }
    }
    mb->finalizeMultiDof();
    mb->setHasSelfCollision(self_collision != 0);
    w->world->addMultiBody(mb);
    w->body = mb;
    // One collider per link: a compound of its shapes.
    for (int link = -1; link < n_links; link++) {
        auto compound = std::make_unique<btCompoundShape>();
        for (int k = 0; k < n_shapes; k++) {
            if (shapes[k].link != link) continue;
            btCollisionShape *child = make_shape(shapes[k]);
            if (!child) return -3;
            child->setMargin(margin);
            compound->addChildShape(btTransform(q4(shapes[k].quat), v3(shapes[k].pos)), child);
            w->shapes.emplace_back(child);
        }
        if (compound->getNumChildShapes() == 0) continue;
        compound->setMargin(margin);
        auto col = std::make_unique<btMultiBodyLinkCollider>(mb, link);
        col->setCollisionShape(compound.get());
        col->setFriction(friction);
        col->setRestitution(w->settings.restitution);
        // Collide with the ground; with each other only when self-collision is on.
        int group = btBroadphaseProxy::DefaultFilter;
        int mask = self_collision ? btBroadphaseProxy::AllFilter : btBroadphaseProxy::StaticFilter;
        w->world->addCollisionObject(col.get(), group, mask);
        if (link < 0) mb->setBaseCollider(col.get());
        else mb->getLink(link).m_collider = col.get();
        w->shapes.emplace_back(std::move(compound));
        w->colliders.push_back(std::move(col));
    }
    for (int i = 0; i < n_links; i++) {
        if (links[i].fixed || links[i].lower > links[i].upper) continue;
        auto c = std::make_unique<btMultiBodyJointLimitConstraint>(mb, i, links[i].lower, links[i].upper);
        c->setMaxAppliedImpulse(1e4);  // the default (100) lets a loaded joint stay past its stop
        w->world->addMultiBodyConstraint(c.get());
        w->limits.push_back(std::move(c));
    }
    // Joint friction as Bullet suggests for it: a motor holding zero velocity
    // that can spend at most the friction torque.
    if (w->settings.joint_friction_nm > 0) {
        for (int i = 0; i < n_links; i++) {
            if (links[i].fixed) continue;
            auto m = std::make_unique<btMultiBodyJointMotor>(mb, i, 0.0, w->settings.joint_friction_nm * w->settings.dt_s);
            w->world->addMultiBodyConstraint(m.get());
            w->frictions.push_back(std::move(m));
        }
    }
    return 0;
}

extern "C" void bs_set_base(bs_world *w, const bs_base_state *b) {
    w->body->setBaseWorldTransform(btTransform(q4(b->quat), v3(b->pos)));
    w->body->setBaseVel(v3(b->vel));
    w->body->setBaseOmega(v3(b->omega));
}

extern "C" void bs_set_joint(bs_world *w, int link, double q, double dq) {
    if (w->fixed[link]) return;
    w->body->setJointPos(link, q);
    w->body->setJointVel(link, dq);
}

extern "C" int bs_project_joint_limits(bs_world *w, const double *lower, const double *upper) {
    int moved = 0;
    for (int i = 0; i < w->body->getNumLinks(); i++) {
        if (w->fixed[i] || lower[i] > upper[i]) continue;
        double q = w->body->getJointPos(i), dq = w->body->getJointVel(i);
        if (q < lower[i]) {
            w->body->setJointPos(i, lower[i]);
            if (dq < 0) w->body->setJointVel(i, 0);
            moved++;
        } else if (q > upper[i]) {
            w->body->setJointPos(i, upper[i]);
            if (dq > 0) w->body->setJointVel(i, 0);
            moved++;
        }
    }
    if (moved) bs_finalize_pose(w);
    return moved;
}

extern "C" void bs_finalize_pose(bs_world *w) {
    btAlignedObjectArray<btQuaternion> scratch_q;
    btAlignedObjectArray<btVector3> scratch_m;
    w->body->forwardKinematics(scratch_q, scratch_m);
    w->body->updateCollisionObjectWorldTransforms(scratch_q, scratch_m);
}

extern "C" void bs_set_torques(bs_world *w, const double *tau) {
    for (int i = 0; i < w->body->getNumLinks(); i++)
        if (!w->fixed[i]) w->body->addJointTorque(i, tau[i]);
}

extern "C" void bs_add_base_force(bs_world *w, const double f[3]) { w->body->addBaseForce(v3(f)); }

extern "C" void bs_step(bs_world *w) { w->world->stepSimulation(w->settings.dt_s, 0, w->settings.dt_s); }

extern "C" void bs_get_base(bs_world *w, bs_base_state *out) {
    const btTransform &t = w->body->getBaseWorldTransform();
    put3(t.getOrigin(), out->pos);
    put4(t.getRotation(), out->quat);
    put3(w->body->getBaseVel(), out->vel);
    put3(w->body->getBaseOmega(), out->omega);
}

extern "C" void bs_get_joints(bs_world *w, double *q, double *dq) {
    for (int i = 0; i < w->body->getNumLinks(); i++) {
        q[i] = w->fixed[i] ? 0 : w->body->getJointPos(i);
        dq[i] = w->fixed[i] ? 0 : w->body->getJointVel(i);
    }
}

extern "C" double bs_contacts(bs_world *w, double *force, int *points, int *self_points) {
    const int n = w->body->getNumLinks() + 1;
    for (int i = 0; i < 3 * n; i++) force[i] = 0;
    for (int i = 0; i < n; i++) points[i] = 0;
    double deepest = 0;
    *self_points = 0;
    const double dt = w->settings.dt_s;
    btDispatcher *d = w->world->getDispatcher();
    for (int m = 0; m < d->getNumManifolds(); m++) {
        btPersistentManifold *pm = d->getManifoldByIndexInternal(m);
        const btMultiBodyLinkCollider *a = btMultiBodyLinkCollider::upcast(pm->getBody0());
        const btMultiBodyLinkCollider *b = btMultiBodyLinkCollider::upcast(pm->getBody1());
        // Robot-robot pairs are counted (legs meeting); forces are the ground's only.
        if (a && b) {
            for (int p = 0; p < pm->getNumContacts(); p++)
                if (pm->getContactPoint(p).getDistance() <= 0) *self_points += 1;
            continue;
        }
        if (!a && !b) continue;
        const btMultiBodyLinkCollider *ours = a ? a : b;
        const double sign = a ? 1.0 : -1.0;  // the normal points from body1 to body0
        const int slot = ours->m_link + 1;
        for (int p = 0; p < pm->getNumContacts(); p++) {
            const btManifoldPoint &pt = pm->getContactPoint(p);
            btVector3 f = pt.m_normalWorldOnB * (pt.getAppliedImpulse() / dt) +
                          pt.m_lateralFrictionDir1 * (pt.m_appliedImpulseLateral1 / dt) +
                          pt.m_lateralFrictionDir2 * (pt.m_appliedImpulseLateral2 / dt);
            f *= sign;
            force[3 * slot] += f.x();
            force[3 * slot + 1] += f.y();
            force[3 * slot + 2] += f.z();
            points[slot] += 1;
            if (pt.getDistance() < deepest) deepest = pt.getDistance();
        }
    }
    return -deepest;
}

extern "C" void bs_set_friction(bs_world *w, double friction) {
    for (auto &c : w->colliders) c->setFriction(friction);
}

extern "C" int bs_add_ground_boxes(bs_world *w, const double *boxes, int n_boxes, double margin) {
    if (w->terrain) return -1;
    if (n_boxes <= 0) return 0;
    w->terrain_shape.reset(new btCompoundShape(true, n_boxes));
    for (int k = 0; k < n_boxes; k++) {
        const double *b = boxes + 10 * k;
        auto box = std::make_unique<btBoxShape>(v3(b + 7));
        box->setMargin(margin);
        w->terrain_shape->addChildShape(btTransform(q4(b + 3), v3(b)), box.get());
        w->terrain_boxes.push_back(std::move(box));
    }
    btRigidBody::btRigidBodyConstructionInfo ci(0, nullptr, w->terrain_shape.get());
    w->terrain.reset(new btRigidBody(ci));
    w->terrain->setFriction(w->settings.ground_friction);
    w->terrain->setRestitution(w->settings.restitution);
    w->world->addRigidBody(w->terrain.get());
    return 0;
}
