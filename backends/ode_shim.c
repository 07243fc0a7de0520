/*
 * gaitbench ODE shim: one call rolls out a batch of whole episodes in C.
 *
 * The shim owns no robot knowledge: the harness parses the URDF and hands over
 * bodies (mass, inertia, initial pose of the centre of mass), box geoms, joints
 * (hinge, slider or fixed; parent -1 is the world) and per-step joint commands.
 * Each episode builds a fresh world, so episodes are independent and, with
 * dWorldStep (the default) or QuickStep seeded by dRandSetSeed, reproducible.
 *
 * Actuators (both hard velocity motors with a torque cap = the joint's effort):
 *   model 0 "velocity": dParamVel = command (rad/s).
 *   model 1 "spring":   dParamVel = (kp / kd) * (command - q), command a target angle.
 * Contacts: robot geoms against the floor plane z = 0 only (no self-collision),
 * Coulomb friction mu, restitution 0.
 */
#include <math.h>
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
    const int *geom_body;       /* ngeom */
    const double *geom_size;    /* ngeom x 3, box full sizes */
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
    double dt, friction, kp, kd;
    double gravity[3];
    int model;   /* 0 velocity, 1 spring */
    int stepper; /* 0 dWorldStep, 1 dWorldQuickStep */
    int quick_iterations;
    unsigned long seed;
    double fudge; /* dParamFudgeFactor of the hinges */
    int weld_base; /* 1: the base body is fixed to the world where it starts */
    int bare;      /* 1: read joint angles only (the speed baseline of the benchmark) */
} gb_model;

typedef struct {
    dWorldID world;
    dSpaceID space;
    dJointGroupID contacts;
    dGeomID floor;
    double mu;
} gb_ctx;

static int gb_initialised = 0;

int gb_init(void) {
    if (!gb_initialised) {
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

/* Returns 0; status[b] = 0 ok, 1 non-finite or absurd state (episode stopped).
 * body_pos (B x (T+1) x nbody x 3) and body_quat (... x 4) are filled when not NULL. */
int gb_rollout(const gb_model *m, int batch, int steps, const double *commands,
               double *base_pos, double *base_quat, double *com, double *joint_pos, int *status,
               double *body_pos, double *body_quat) {
    if (!gb_initialised && gb_init() < 0) return -1;
    int J = m->nmotor;
    int motor_joint[64];
    if (J > 64) return -2;
    for (int j = 0; j < m->njoint; j++)
        if (m->joint_motor[j] >= 0) motor_joint[m->joint_motor[j]] = j;
    double total_w = 0.0;
    for (int i = 0; i < m->nbody; i++) total_w += m->body_com_weight[i];

    for (int b = 0; b < batch; b++) {
        gb_ctx ctx;
        ctx.world = dWorldCreate();
        ctx.space = dHashSpaceCreate(0);
        ctx.contacts = dJointGroupCreate(0);
        ctx.mu = m->friction;
        dWorldSetGravity(ctx.world, m->gravity[0], m->gravity[1], m->gravity[2]);
        dWorldSetERP(ctx.world, 0.2);
        dWorldSetCFM(ctx.world, 1e-6);
        dWorldSetQuickStepNumIterations(ctx.world, m->quick_iterations);
        ctx.floor = dCreatePlane(ctx.space, 0, 0, 1, 0);
        if (m->stepper == 1) dRandSetSeed(m->seed);

        dBodyID bodies[256];
        dJointID joints[256];
        if (m->nbody > 256 || m->njoint > 256) return -3;
        for (int i = 0; i < m->nbody; i++) {
            dBodyID body = dBodyCreate(ctx.world);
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
            bodies[i] = body;
        }
        for (int g = 0; g < m->ngeom; g++) {
            const double *s = m->geom_size + 3 * g;
            dGeomID geom = dCreateBox(ctx.space, s[0], s[1], s[2]);
            dGeomSetBody(geom, bodies[m->geom_body[g]]);
            dGeomSetOffsetPosition(geom, m->geom_pos[3 * g], m->geom_pos[3 * g + 1], m->geom_pos[3 * g + 2]);
            dQuaternion q = {m->geom_quat[4 * g], m->geom_quat[4 * g + 1], m->geom_quat[4 * g + 2],
                             m->geom_quat[4 * g + 3]};
            dGeomSetOffsetQuaternion(geom, q);
        }
        for (int j = 0; j < m->njoint; j++) {
            int type = m->joint_type[j];
            dJointID jt;
            if (type == 0) jt = dJointCreateHinge(ctx.world, 0);
            else if (type == 1) jt = dJointCreateSlider(ctx.world, 0);
            else jt = dJointCreateFixed(ctx.world, 0);
            dBodyID parent = m->joint_parent[j] >= 0 ? bodies[m->joint_parent[j]] : 0;
            /* (child, parent): ODE measures body1 relative to body2, the URDF's sign. */
            dJointAttach(jt, bodies[m->joint_child[j]], parent);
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
                }
                dJointSetHingeParam(jt, dParamFMax, m->joint_motor[j] >= 0 ? m->joint_effort[j] : 0.0);
                /* At a stop, a motor driving away from it gets too much force for one step
                   (ODE manual, dParamFudgeFactor): scale that excess away. */
                dJointSetHingeParam(jt, dParamFudgeFactor, m->fudge);
            } else if (type == 1 && m->joint_limited[j]) {
                dJointSetSliderParam(jt, dParamLoStop, m->joint_lower[j]);
                dJointSetSliderParam(jt, dParamHiStop, m->joint_upper[j]);
            }
            joints[j] = jt;
        }

        if (m->weld_base) {
            dJointID weld = dJointCreateFixed(ctx.world, 0);
            dJointAttach(weld, bodies[m->base_body], 0);
            dJointSetFixed(weld);
        }
        int ok = 1;
        for (int t = 0; t <= steps; t++) {
            /* Read-out of the state at time t * dt. */
            dBodyID base = bodies[m->base_body];
            const dReal *p = dBodyGetPosition(base), *q = dBodyGetQuaternion(base);
            double *bp = base_pos + ((size_t)b * (steps + 1) + t) * 3;
            double *bq = base_quat + ((size_t)b * (steps + 1) + t) * 4;
            double *cm = com + ((size_t)b * (steps + 1) + t) * 3;
            double *jp = joint_pos + ((size_t)b * (steps + 1) + t) * J;
            for (int k = 0; k < 3; k++) bp[k] = p[k];
            for (int k = 0; k < 4; k++) bq[k] = q[k];
            cm[0] = cm[1] = cm[2] = 0.0;
            for (int i = 0; i < m->nbody && !m->bare; i++) {
                const dReal *bpos = dBodyGetPosition(bodies[i]);
                for (int k = 0; k < 3; k++) cm[k] += m->body_com_weight[i] * bpos[k] / total_w;
            }
            for (int k = 0; k < J; k++) jp[k] = joint_value(joints[motor_joint[k]], m->joint_type[motor_joint[k]]);
            if (body_pos && body_quat) {
                size_t o = ((size_t)b * (steps + 1) + t) * m->nbody;
                for (int i = 0; i < m->nbody; i++) {
                    const dReal *bpos = dBodyGetPosition(bodies[i]), *bq = dBodyGetQuaternion(bodies[i]);
                    for (int k = 0; k < 3; k++) body_pos[(o + i) * 3 + k] = bpos[k];
                    for (int k = 0; k < 4; k++) body_quat[(o + i) * 4 + k] = bq[k];
                }
            }
            int finite = 1;
            for (int k = 0; k < 3; k++) if (!isfinite(bp[k]) || fabs(bp[k]) > 1e6) finite = 0;
            if (!finite) ok = 0;
            if (!ok || t == steps) {
                if (!ok) /* fill the rest with NaN: the harness reads it as diverged */
                    for (int r = t; r <= steps; r++) {
                        size_t o = (size_t)b * (steps + 1) + r;
                        for (int k = 0; k < 3; k++) base_pos[o * 3 + k] = com[o * 3 + k] = NAN;
                        for (int k = 0; k < 4; k++) base_quat[o * 4 + k] = NAN;
                        for (int k = 0; k < J; k++) joint_pos[o * J + k] = NAN;
                    }
                break;
            }
            /* Actuate with the command of step t, then advance. */
            const double *cmd = commands + ((size_t)b * steps + t) * J;
            for (int k = 0; k < J; k++) {
                int j = motor_joint[k];
                double v = cmd[k];
                if (m->model == 1) v = (m->kp / m->kd) * (cmd[k] - jp[k]);
                dJointSetHingeParam(joints[j], dParamVel, v);
            }
            dSpaceCollide(ctx.space, &ctx, near_callback);
            if (m->stepper == 1) dWorldQuickStep(ctx.world, m->dt);
            else dWorldStep(ctx.world, m->dt);
            dJointGroupEmpty(ctx.contacts);
        }
        status[b] = ok ? 0 : 1;
        dJointGroupDestroy(ctx.contacts);
        dSpaceDestroy(ctx.space);
        dWorldDestroy(ctx.world);
    }
    return 0;
}
