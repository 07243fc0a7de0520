/*
 * gaitbench ODE shim: one call rolls out a batch of whole episodes in C.
 *
 * The shim owns no robot knowledge: the harness parses the URDF and hands over
 * bodies (mass, inertia, initial pose of the centre of mass), box geoms, joints
 * (hinge, slider or fixed; parent -1 is the world) and per-step joint commands.
 * Each episode builds a fresh world, so episodes are independent; dWorldStep (the
 * direct solver, no random constraint order) makes them reproducible.
 *
 * Actuators: the harness's torque law (backends.common.joint_torque) at every physics
 * step, from that step's joint angle q and rate qd, capped at the joint's effort and applied
 * with dJointAddHingeTorque (the hinge motors are off):
 *   model 0 "velocity": tau = gain_k (command - qd), command a target rate (rad/s).
 *   model 1 "spring":   tau = kp (command - q) - kd qd, command a target angle (rad).
 * or ODE's own hinge motor (model 2 "motor"): dParamVel the command, a target rate, reached
 * within each step by a constraint force of at most dParamFMax, the joint's effort.
 * A command is held for `substeps` physics steps of dt each (one control step).
 * Contacts: robot geoms against the floor plane z = 0 only (no self-collision),
 * Coulomb friction mu, restitution 0.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <ode/ode.h>

#define GB_MAX_CONTACTS 8

typedef struct {
    int nbody, ngeom, njoint, nmotor;
    const double *body_mass;    /* nbody */
    const double *body_inertia; /* nbody x 9, about the COM, body frame */
    const double *body_pos;     /* nbody x 3, COM in the world at t = 0 */
    const double *body_quat;    /* nbody x 4 (w, x, y, z) */
    const double *body_com_weight; /* nbody: mass counted in the robot's centre of mass */
    int nlink;                  /* the link frames read out (the robot's subtree, in its order) */
    const int *link_body;       /* nlink: the body each link frame is fixed to */
    const double *link_offset;  /* nlink x 3: the frame's origin from the body's COM, body frame */
    const double *link_quat;    /* nlink x 4 (w, x, y, z): the frame's orientation in the body's frame */
    const int *geom_body;       /* ngeom */
    const int *geom_type;       /* ngeom: 0 box, 1 sphere, 2 cylinder, 3 capsule (along the geom's z) */
    const double *geom_size;    /* ngeom x 3: box full sizes; sphere (r); cylinder, capsule (r, length) */
    const double *geom_pos;     /* ngeom x 3, offset from the body COM, body frame */
    const double *geom_quat;    /* ngeom x 4 */
    const int *joint_type;      /* njoint: 0 hinge, 1 slider, 2 fixed */
    const int *joint_parent;    /* -1 = world */
    const int *joint_child;
    const double *joint_anchor; /* njoint x 3, world */
    const double *joint_axis;   /* njoint x 3, world */
    const double *joint_lower, *joint_upper, *joint_effort;
    const int *joint_limited;
    const int *joint_motor;     /* motor index or -1 */
    int base_body;
    double dt, friction, kp, kd; /* dt: the physics step */
    int substeps;                 /* physics steps per command */
    const double *motor_gain;     /* nmotor: the velocity law's kv_k */
    double gravity[3];
    int model;   /* 0 velocity, 1 spring, 2 ODE's own hinge motor (dParamVel, dParamFMax) */
    double fudge; /* dParamFudgeFactor of the hinges */
    double stop_erp; /* dParamStopERP of the hinges' stops */
    int weld_base; /* 1: the base body is fixed to the world where it starts */
    int bare;      /* 1: read joint angles only (the speed baseline of the benchmark) */
    int terminate; /* 1: end an episode at the first sample that is down (com_fraction, cos_tilt) */
    double com_fraction, cos_tilt;
    volatile int abandon; /* set from another thread (an interrupt): gb_rollout returns -2 before its next episode */
} gb_model;

typedef struct {
    dWorldID world;
    dSpaceID space;
    dJointGroupID contacts;
    dGeomID floor;
    double mu;
    dThreadingImplementationID threading; /* the world's own: ODE's default one is shared by every world */
} gb_ctx;

static int gb_initialised = 0;

/* ODE's errors (dError) and failed checks (dDebug) end the process once their handler
 * returns (exit, abort): a worker that vanishes, an interpreter that dies. The shim's handler
 * jumps back instead to the call that was stepping (each thread its own jump target), which
 * ends that episode as failed with ODE's message (gb_last_error); the failed world is not
 * touched again and not freed (its state is unknown). */
static __thread jmp_buf *gb_jump = NULL;
static __thread char gb_message[512];

static void gb_on_error(int num, const char *msg, va_list ap) {
    int n = snprintf(gb_message, sizeof gb_message, "ODE error %d: ", num);
    vsnprintf(gb_message + n, sizeof gb_message - (size_t)n, msg, ap);
    if (gb_jump) longjmp(*gb_jump, 1);
    fprintf(stderr, "%s\n", gb_message); /* outside a shim call: ODE ends the process */
}

const char *gb_last_error(void) { return gb_message; }

int gb_init(void) {
    if (!gb_initialised) {
        dSetErrorHandler(gb_on_error);
        dSetDebugHandler(gb_on_error);
        if (!dInitODE2(0)) return -1;
        dAllocateODEDataForThread(dAllocateMaskAll);
        gb_initialised = 1;
    }
    return dCheckConfiguration("ODE_double_precision") ? 1 : 0;
}

#ifndef GB_ODE_VERSION
#define GB_ODE_VERSION "unknown"
#endif

/* The libode version seen by pkg-config at build time. */
const char *gb_version(void) { return GB_ODE_VERSION; }

static void near_callback(void *data, dGeomID a, dGeomID b) {
    gb_ctx *ctx = (gb_ctx *)data;
    if (a != ctx->floor && b != ctx->floor) return; /* no self-collision */
    dContact contact[GB_MAX_CONTACTS];
    int n = dCollide(a, b, GB_MAX_CONTACTS, &contact[0].geom, sizeof(dContact));
    dBodyID ba = dGeomGetBody(a), bb = dGeomGetBody(b);
    for (int i = 0; i < n; i++) {
        contact[i].surface.mode = dContactApprox1;
        contact[i].surface.mu = ctx->mu;
        contact[i].surface.bounce = 0.0;
        dJointID c = dJointCreateContact(ctx->world, ctx->contacts, &contact[i]);
        dJointAttach(c, ba, bb);
    }
}

static double joint_value(dJointID j, int type) {
    if (type == 0) return dJointGetHingeAngle(j);
    if (type == 1) return dJointGetSliderPosition(j);
    return 0.0;
}

static double joint_rate(dJointID j, int type) {
    if (type == 0) return dJointGetHingeAngleRate(j);
    if (type == 1) return dJointGetSliderPositionRate(j);
    return 0.0;
}

/* One episode: a world built from the model, stepped by gb_step, freed by gb_end. */
typedef struct {
    const gb_model *m;
    gb_ctx ctx;
    dBodyID bodies[256];
    dJointID joints[256];
    int motor_joint[64];
    double total_w;
    int failed; /* an ODE error ended it: gb_step does nothing, gb_read reports it non-finite */
} gb_episode;

/* The size of the model struct, so that the Python side can check its ctypes mirror. */
size_t gb_model_size(void) { return sizeof(gb_model); }

/* 0 when every index of the model is in range and the motors are numbered 0..nmotor-1 with
 * no gap and no repeat; else a code naming the first problem (the adapter's message). */
int gb_check(const gb_model *m) {
    if (m->nmotor < 0 || m->nmotor > 64) return 1;
    if (m->nbody < 1 || m->nbody > 256 || m->njoint < 0 || m->njoint > 256 || m->ngeom < 0) return 2;
    if (m->base_body < 0 || m->base_body >= m->nbody) return 3;
    if (m->nlink < 0 || m->nlink > 256) return 2;
    for (int l = 0; l < m->nlink; l++)
        if (m->link_body[l] < 0 || m->link_body[l] >= m->nbody) return 9;
    for (int g = 0; g < m->ngeom; g++)
        if (m->geom_body[g] < 0 || m->geom_body[g] >= m->nbody) return 4;
    for (int g = 0; g < m->ngeom; g++)
        if (m->geom_type[g] < 0 || m->geom_type[g] > 3) return 8;
    int seen[64] = {0};
    for (int j = 0; j < m->njoint; j++) {
        if (m->joint_parent[j] < -1 || m->joint_parent[j] >= m->nbody) return 5;
        if (m->joint_child[j] < 0 || m->joint_child[j] >= m->nbody) return 5;
        int k = m->joint_motor[j];
        if (k < -1 || k >= m->nmotor) return 6;
        if (k >= 0 && seen[k]++) return 7;
    }
    for (int k = 0; k < m->nmotor; k++)
        if (!seen[k]) return 7;
    return 0;
}

static gb_episode *build(const gb_model *m, gb_episode *e);

gb_episode *gb_begin(const gb_model *m) {
    /* ODE needs per-thread data in every thread that steps a world (the harness may roll
       out two ODE batches at once from two threads); a no-op once allocated. */
    dAllocateODEDataForThread(dAllocateMaskAll);
    gb_message[0] = 0;
    if (!gb_initialised && gb_init() < 0) return NULL;
    if (gb_check(m) != 0) return NULL;
    gb_episode *e = (gb_episode *)calloc(1, sizeof(gb_episode));
    if (!e) return NULL;
    jmp_buf here;
    if (setjmp(here)) { gb_jump = NULL; free(e); return NULL; } /* ODE refused the model: gb_last_error */
    gb_jump = &here;
    build(m, e);
    gb_jump = NULL;
    return e;
}

static gb_episode *build(const gb_model *m, gb_episode *e) {
    e->m = m;
    for (int j = 0; j < m->njoint; j++)
        if (m->joint_motor[j] >= 0) e->motor_joint[m->joint_motor[j]] = j;
    for (int i = 0; i < m->nbody; i++) e->total_w += m->body_com_weight[i];
    gb_ctx *ctx = &e->ctx;
    ctx->world = dWorldCreate();
    /* A self-threaded (single-thread) implementation per world, so that two threads can step
       two worlds at once: the process-wide default keeps one job list for all of them. */
    ctx->threading = dThreadingAllocateSelfThreadedImplementation();
    dWorldSetStepThreadingImplementation(ctx->world, dThreadingImplementationGetFunctions(ctx->threading),
                                         ctx->threading);
    ctx->space = dHashSpaceCreate(0);
    ctx->contacts = dJointGroupCreate(0);
    ctx->mu = m->friction;
    dWorldSetGravity(ctx->world, m->gravity[0], m->gravity[1], m->gravity[2]);
    dWorldSetERP(ctx->world, 0.2);
    dWorldSetCFM(ctx->world, 1e-6);
    ctx->floor = dCreatePlane(ctx->space, 0, 0, 1, 0);
    for (int i = 0; i < m->nbody; i++) {
        dBodyID body = dBodyCreate(ctx->world);
        const double *I = m->body_inertia + 9 * i;
        dMass mass;
        dMassSetZero(&mass);
        dMassSetParameters(&mass, m->body_mass[i], 0, 0, 0, I[0], I[4], I[8], I[1], I[2], I[5]);
        dBodySetMass(body, &mass);
        dBodySetPosition(body, m->body_pos[3 * i], m->body_pos[3 * i + 1], m->body_pos[3 * i + 2]);
        dQuaternion q = {m->body_quat[4 * i], m->body_quat[4 * i + 1], m->body_quat[4 * i + 2],
                         m->body_quat[4 * i + 3]};
        dBodySetQuaternion(body, q);
        dBodySetAutoDisableFlag(body, 0);
        e->bodies[i] = body;
    }
    for (int g = 0; g < m->ngeom; g++) {
        const double *sz = m->geom_size + 3 * g;
        int type = m->geom_type[g];
        dGeomID geom = type == 1 ? dCreateSphere(ctx->space, sz[0])
                     : type == 2 ? dCreateCylinder(ctx->space, sz[0], sz[1])
                     : type == 3 ? dCreateCapsule(ctx->space, sz[0], sz[1])
                     : dCreateBox(ctx->space, sz[0], sz[1], sz[2]);
        dGeomSetBody(geom, e->bodies[m->geom_body[g]]);
        dGeomSetOffsetPosition(geom, m->geom_pos[3 * g], m->geom_pos[3 * g + 1], m->geom_pos[3 * g + 2]);
        dQuaternion q = {m->geom_quat[4 * g], m->geom_quat[4 * g + 1], m->geom_quat[4 * g + 2],
                         m->geom_quat[4 * g + 3]};
        dGeomSetOffsetQuaternion(geom, q);
    }
    for (int j = 0; j < m->njoint; j++) {
        int type = m->joint_type[j];
        dJointID jt;
        if (type == 0) jt = dJointCreateHinge(ctx->world, 0);
        else if (type == 1) jt = dJointCreateSlider(ctx->world, 0);
        else jt = dJointCreateFixed(ctx->world, 0);
        dBodyID parent = m->joint_parent[j] >= 0 ? e->bodies[m->joint_parent[j]] : 0;
        /* (child, parent): ODE measures body1 relative to body2, the URDF's sign. */
        dJointAttach(jt, e->bodies[m->joint_child[j]], parent);
        const double *a = m->joint_anchor + 3 * j, *ax = m->joint_axis + 3 * j;
        if (type == 0) {
            dJointSetHingeAnchor(jt, a[0], a[1], a[2]);
            dJointSetHingeAxis(jt, ax[0], ax[1], ax[2]);
        } else if (type == 1) {
            dJointSetSliderAxis(jt, ax[0], ax[1], ax[2]);
        } else {
            dJointSetFixed(jt);
        }
        if (type == 0) {
            if (m->joint_limited[j]) {
                dJointSetHingeParam(jt, dParamLoStop, m->joint_lower[j]);
                dJointSetHingeParam(jt, dParamHiStop, m->joint_upper[j]);
                dJointSetHingeParam(jt, dParamStopERP, m->stop_erp);
            }
            /* motors off (torques are applied), or ODE's own motor up to the effort (model 2) */
            dJointSetHingeParam(jt, dParamFMax, m->model == 2 && m->joint_motor[j] >= 0 ? m->joint_effort[j] : 0.0);
            /* At a stop, a motor driving away from it gets too much force for one step
               (ODE manual, dParamFudgeFactor): scale that excess away. */
            dJointSetHingeParam(jt, dParamFudgeFactor, m->fudge);
        } else if (type == 1 && m->joint_limited[j]) {
            dJointSetSliderParam(jt, dParamLoStop, m->joint_lower[j]);
            dJointSetSliderParam(jt, dParamHiStop, m->joint_upper[j]);
        }
        e->joints[j] = jt;
    }
    if (m->weld_base) {
        dJointID weld = dJointCreateFixed(ctx->world, 0);
        dJointAttach(weld, e->bodies[m->base_body], 0);
        dJointSetFixed(weld);
    }
    return e;
}

/* Read the state at the current time; any output may be NULL. Returns 1 if the base is finite
 * and within 1e6 m, else 0. */
/* Move every body to pos (nbody x 3, centres of mass) and quat (nbody x 4, w x y z), at rest:
 * a posed start. The joints were attached at the zero pose, so their angles read the pose. */
void gb_pose(gb_episode *e, const double *pos, const double *quat) {
    for (int i = 0; i < e->m->nbody; i++) {
        dBodyID body = e->bodies[i];
        dBodySetPosition(body, pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]);
        dQuaternion q = {quat[4 * i], quat[4 * i + 1], quat[4 * i + 2], quat[4 * i + 3]};
        dBodySetQuaternion(body, q);
        dBodySetLinearVel(body, 0, 0, 0);
        dBodySetAngularVel(body, 0, 0, 0);
    }
}

/* Link frame l of episode e: its origin p + R o and its orientation q (x) r, normalised with
 * w >= 0 (R, q the body's rotation and quaternion as ODE holds them; o, r the model's offset). */
static void link_frame(const gb_episode *e, int l, double *pos, double *quat) {
    const gb_model *m = e->m;
    dBodyID body = e->bodies[m->link_body[l]];
    const dReal *p = dBodyGetPosition(body), *R = dBodyGetRotation(body), *q = dBodyGetQuaternion(body);
    const double *o = m->link_offset + 3 * l, *r = m->link_quat + 4 * l;
    for (int k = 0; k < 3; k++) pos[k] = p[k] + R[4 * k] * o[0] + R[4 * k + 1] * o[1] + R[4 * k + 2] * o[2];
    double w = q[0] * r[0] - q[1] * r[1] - q[2] * r[2] - q[3] * r[3];
    double x = q[0] * r[1] + q[1] * r[0] + q[2] * r[3] - q[3] * r[2];
    double y = q[0] * r[2] - q[1] * r[3] + q[2] * r[0] + q[3] * r[1];
    double z = q[0] * r[3] + q[1] * r[2] - q[2] * r[1] + q[3] * r[0];
    double s = (w < 0 ? -1.0 : 1.0) / sqrt(w * w + x * x + y * y + z * z);
    quat[0] = w * s, quat[1] = x * s, quat[2] = y * s, quat[3] = z * s;
}

int gb_read(const gb_episode *e, double *base_pos, double *base_quat, double *com, double *joint_pos,
            double *joint_vel, double *link_pos, double *link_quat) {
    const gb_model *m = e->m;
    if (e->failed) { /* NaN everywhere: the harness reads it as diverged */
        double *outs[7] = {base_pos, base_quat, com, joint_pos, joint_vel, link_pos, link_quat};
        int sizes[7] = {3, 4, 3, m->nmotor, m->nmotor, 3 * m->nlink, 4 * m->nlink};
        for (int o = 0; o < 7; o++)
            if (outs[o]) for (int k = 0; k < sizes[o]; k++) outs[o][k] = NAN;
        return 0;
    }
    const dReal *p = dBodyGetPosition(e->bodies[m->base_body]), *q = dBodyGetQuaternion(e->bodies[m->base_body]);
    int finite = 1;
    for (int k = 0; k < 3; k++) if (!isfinite(p[k]) || fabs(p[k]) > 1e6) finite = 0;
    if (base_pos) for (int k = 0; k < 3; k++) base_pos[k] = p[k];
    if (base_quat) for (int k = 0; k < 4; k++) base_quat[k] = q[k];
    if (com) {
        com[0] = com[1] = com[2] = 0.0;
        for (int i = 0; i < m->nbody && !m->bare; i++) {
            const dReal *bp = dBodyGetPosition(e->bodies[i]);
            for (int k = 0; k < 3; k++) com[k] += m->body_com_weight[i] * bp[k] / e->total_w;
        }
    }
    for (int k = 0; k < m->nmotor; k++) {
        int j = e->motor_joint[k];
        if (joint_pos) joint_pos[k] = joint_value(e->joints[j], m->joint_type[j]);
        if (joint_vel) joint_vel[k] = joint_rate(e->joints[j], m->joint_type[j]);
    }
    if (link_pos && link_quat)
        for (int l = 0; l < m->nlink; l++) link_frame(e, l, link_pos + 3 * l, link_quat + 4 * l);
    return finite;
}

/* Hold one command for one control step: at each of the substeps, the torque law from the
 * current joint state (and ``force``, when not NULL, on the base body's centre of mass, world
 * frame), then one physics step. Returns 0, or 1 when ODE raised an error (the episode has
 * failed: gb_last_error says why). */
int gb_step_force(gb_episode *e, const double *command, const double *force) {
    const gb_model *m = e->m;
    if (e->failed) return 1;
    jmp_buf here;
    if (setjmp(here)) { gb_jump = NULL; e->failed = 1; return 1; }
    gb_jump = &here;
    for (int s = 0; s < m->substeps; s++) {
        for (int k = 0; k < m->nmotor; k++) {
            int j = e->motor_joint[k];
            dJointID jt = e->joints[j];
            if (m->model == 2) { /* ODE's motor reaches the rate within the step, up to dParamFMax */
                dJointSetHingeParam(jt, dParamVel, command[k]);
                continue;
            }
            double q = joint_value(jt, m->joint_type[j]), qd = joint_rate(jt, m->joint_type[j]);
            double tau = m->model == 1 ? m->kp * (command[k] - q) - m->kd * qd : m->motor_gain[k] * (command[k] - qd);
            double cap = m->joint_effort[j];
            if (tau > cap) tau = cap;
            if (tau < -cap) tau = -cap;
            dJointAddHingeTorque(jt, tau);
        }
        if (force) dBodyAddForce(e->bodies[m->base_body], force[0], force[1], force[2]); /* cleared by the step */
        dSpaceCollide(e->ctx.space, &e->ctx, near_callback);
        dWorldStep(e->ctx.world, m->dt);
        dJointGroupEmpty(e->ctx.contacts);
    }
    gb_jump = NULL;
    return 0;
}

int gb_step(gb_episode *e, const double *command) { return gb_step_force(e, command, NULL); }

/* A lockstep closed loop's calls for n episodes at once, one call per control step instead of one
 * per episode: gb_read of episode i into row i of each (n, size) array (joint rates not read),
 * and gb_step_force of episode i with row i of ``command`` (n, nmotor) and, when ``force`` is not
 * NULL and its row i is not zero, row i of ``force`` (n, 3). */
void gb_read_many(gb_episode *const *eps, int n, double *base_pos, double *base_quat, double *com,
                  double *joint_pos, double *link_pos, double *link_quat) {
    for (int i = 0; i < n; i++) {
        const gb_model *m = eps[i]->m;
        gb_read(eps[i], base_pos + 3 * i, base_quat + 4 * i, com + 3 * i, joint_pos + (size_t)m->nmotor * i, NULL,
                link_pos + (size_t)3 * m->nlink * i, link_quat + (size_t)4 * m->nlink * i);
    }
}

void gb_step_many(gb_episode *const *eps, int n, const double *command, const double *force) {
    for (int i = 0; i < n; i++) {
        const double *f = force ? force + 3 * i : NULL;
        if (f && f[0] == 0.0 && f[1] == 0.0 && f[2] == 0.0) f = NULL;
        gb_step_force(eps[i], command + (size_t)eps[i]->m->nmotor * i, f);
    }
}

/* What ODE itself holds of the model it was given (the import-parity check reads this, not the
 * model handed in): each body's mass, its inertia about its centre of mass in its own frame
 * (nbody x 9, row-major) and its orientation (nbody x 4, w x y z); each joint's axis in the
 * world (njoint x 3) and its stops (-inf / +inf where ODE has none). Outputs may be NULL. */
void gb_info(const gb_episode *e, double *body_mass, double *body_inertia, double *body_quat, double *joint_axis,
             double *joint_lower, double *joint_upper) {
    const gb_model *m = e->m;
    for (int i = 0; i < m->nbody; i++) {
        dMass mass;
        dBodyGetMass(e->bodies[i], &mass);
        if (body_mass) body_mass[i] = mass.mass;
        if (body_inertia)
            for (int r = 0; r < 3; r++)
                for (int c = 0; c < 3; c++) body_inertia[9 * i + 3 * r + c] = mass.I[4 * r + c]; /* dMatrix3 rows are 4 wide */
        if (body_quat) {
            const dReal *q = dBodyGetQuaternion(e->bodies[i]);
            for (int k = 0; k < 4; k++) body_quat[4 * i + k] = q[k];
        }
    }
    for (int j = 0; j < m->njoint; j++) {
        dJointID jt = e->joints[j];
        dVector3 ax = {0, 0, 0, 0};
        double lo = -dInfinity, hi = dInfinity;
        if (m->joint_type[j] == 0) {
            dJointGetHingeAxis(jt, ax);
            lo = dJointGetHingeParam(jt, dParamLoStop);
            hi = dJointGetHingeParam(jt, dParamHiStop);
        } else if (m->joint_type[j] == 1) {
            dJointGetSliderAxis(jt, ax);
            lo = dJointGetSliderParam(jt, dParamLoStop);
            hi = dJointGetSliderParam(jt, dParamHiStop);
        }
        if (joint_axis)
            for (int k = 0; k < 3; k++) joint_axis[3 * j + k] = ax[k];
        if (joint_lower) joint_lower[j] = lo;
        if (joint_upper) joint_upper[j] = hi;
    }
}

void gb_end(gb_episode *e) {
    if (!e) return;
    if (e->failed) { free(e); return; } /* the failed world is left as ODE left it */
    dJointGroupDestroy(e->ctx.contacts);
    dSpaceDestroy(e->ctx.space);
    dWorldDestroy(e->ctx.world);
    dThreadingFreeImplementation(e->ctx.threading);
    free(e);
}

/* Copy sample t of episode b over samples t+1 .. steps (an episode that ended early). */
static void hold(const gb_model *m, int b, int t, int steps, double *base_pos, double *base_quat, double *com,
                 double *joint_pos, double *link_pos, double *link_quat) {
    int J = m->nmotor, nb = m->nlink;
    size_t o = (size_t)b * (steps + 1) + t;
    for (int r = t + 1; r <= steps; r++) {
        size_t w = (size_t)b * (steps + 1) + r;
        for (int k = 0; k < 3; k++) { base_pos[w * 3 + k] = base_pos[o * 3 + k]; com[w * 3 + k] = com[o * 3 + k]; }
        for (int k = 0; k < 4; k++) base_quat[w * 4 + k] = base_quat[o * 4 + k];
        for (int k = 0; k < J; k++) joint_pos[w * J + k] = joint_pos[o * J + k];
        if (link_pos && link_quat) {
            for (int k = 0; k < nb * 3; k++) link_pos[w * nb * 3 + k] = link_pos[o * nb * 3 + k];
            for (int k = 0; k < nb * 4; k++) link_quat[w * nb * 4 + k] = link_quat[o * nb * 4 + k];
        }
    }
}

/* The Termination test of backends.base, written as in backends.common.is_down. */
static int is_down(const gb_model *m, const double *com, double com_z0, const double *quat) {
    double x = quat[1], y = quat[2];
    return com[2] < m->com_fraction * com_z0 || 1.0 - 2.0 * (x * x + y * y) < m->cos_tilt;
}

/* A batch of whole episodes. Returns 0 (-1: an episode could not start, gb_last_error;
 * -2: abandoned, m->abandon set before an episode);
 * status[b] = 0 ok, 1 non-finite or absurd state, 2 an ODE error (the rest of that episode
 * is NaN). ended[b]: the last simulated sample (steps, or the first
 * sample that is down when m->terminate; the samples after it repeat it). link_pos
 * (B x (T+1) x nlink x 3) and link_quat (... x 4) are filled when not NULL; forces (B x T x 3,
 * or NULL): a force on the base's centre of mass held over each control step. */
int gb_rollout(const gb_model *m, int batch, int steps, const double *commands,
               double *base_pos, double *base_quat, double *com, double *joint_pos, int *status,
               double *link_pos, double *link_quat, int *ended, const double *forces,
               const double *init_pos, const double *init_quat) {
    int J = m->nmotor;
    for (int b = 0; b < batch; b++) {
        if (m->abandon) return -2;
        gb_episode *e = gb_begin(m);
        if (!e) return -1;
        if (init_pos) gb_pose(e, init_pos + (size_t)b * m->nbody * 3, init_quat + (size_t)b * m->nbody * 4);
        int ok = 1, err = 0;
        ended[b] = steps;
        for (int t = 0; t <= steps; t++) {
            size_t o = (size_t)b * (steps + 1) + t;
            double *jp = joint_pos + o * J;
            ok = gb_read(e, base_pos + o * 3, base_quat + o * 4, com + o * 3, jp, NULL,
                         link_pos ? link_pos + o * m->nlink * 3 : NULL,
                         link_quat ? link_quat + o * m->nlink * 4 : NULL);
            if (!ok) { /* fill the rest with NaN: the harness reads it as diverged */
                for (int r = t; r <= steps; r++) {
                    size_t w = (size_t)b * (steps + 1) + r;
                    for (int k = 0; k < 3; k++) base_pos[w * 3 + k] = com[w * 3 + k] = NAN;
                    for (int k = 0; k < 4; k++) base_quat[w * 4 + k] = NAN;
                    for (int k = 0; k < J; k++) joint_pos[w * J + k] = NAN;
                }
                break;
            }
            if (m->terminate && is_down(m, com + o * 3, com[(size_t)b * (steps + 1) * 3 + 2], base_quat + o * 4)) {
                ended[b] = t;
                hold(m, b, t, steps, base_pos, base_quat, com, joint_pos, link_pos, link_quat);
                break;
            }
            if (t == steps) break;
            const double *f = forces ? forces + ((size_t)b * steps + t) * 3 : NULL;
            if (f && f[0] == 0.0 && f[1] == 0.0 && f[2] == 0.0) f = NULL; /* no force: exactly no push */
            err |= gb_step_force(e, commands + ((size_t)b * steps + t) * J, f); /* the next read reports it */
        }
        status[b] = err ? 2 : ok ? 0 : 1;
        gb_end(e);
    }
    return 0;
}
