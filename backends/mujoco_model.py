"""The MuJoCo model of a robot, built once for the adapter (backends.mujoco): the URDF through
MjSpec, the integrator and solver options, soft constraints, contacts, the harness's actuators
and the sensors of backends.mujoco_sensors' layout. Why each setting is what it is stands beside it.
"""

from __future__ import annotations

from pathlib import Path

from robots.canonical import engine_urdf

from .base import RATE_MODELS, ActuatorSpec, BackendError, WorldSpec
from .common import joint_inertia, velocity_gains
from .mujoco_sensors import add_sensors

# The 'motor' model: MuJoCo's velocity actuator at kv = MOTOR_CLOSURE M_jj / h, implicit: one step
# closes kv h / (M + kv h) of a rate error, 99 % on the base-held inertia M_jj, more on less.
MOTOR_CLOSURE = 100.0
# Soft constraints (solref: time constant s, damping ratio), stiffer than MuJoCo's default
# (0.02, 1) so that what is rigid on the other engines is nearly rigid here too; MuJoCo
# advises a time constant of at least 2 physics steps (2 ms at the default 1 ms).
# Joint limits: the default let a joint driven at 2 rad/s into its stop overshoot 0.043
# rad (conformance allows 0.02), and the ankles sank 1.5 mrad into their stops standing.
# Damping ratio 3, not 1: at 1 a joint swinging into its stop bounced off at 18-25 % of its
# approach speed (conformance 'stop-impact', 5 % allowed: stops are inelastic); at 3, 2-3 %.
# Overdamping softens the stop (stiffness 1 / (timeconst dampratio)^2): with the default
# impedance (0.9, 0.95) the ankles sagged 2.1 mrad past their stops standing and the biped
# facing 10 degrees downhill slid 2.3 mm (1 mm allowed); impedance 0.999 makes the stop
# nearly hard again: 0.01 mrad, 0.36 mm (DART, ODE: 0, 0.25 mm).
LIMIT_SOLREF = (0.002, 3.0)
LIMIT_SOLIMP = (0.999, 0.999, 0.001, 0.5, 2.0)
# Contacts: with the default, the biped standing 2 s facing 10 degrees downhill slid 8.4 mm
# (its feet 5.9 mm); with this and the no-slip solver, 0.7 mm (feet 0.2 mm), as the others.
CONTACT_SOLREF = (0.004, 1.0)
NOSLIP_ITERATIONS = 5


def build_model(mujoco, robot, rigid, urdf: Path, world: WorldSpec, actuator: ActuatorSpec):
    """The compiled MjModel of ``robot`` (read from ``urdf``; ``rigid``: its robots.rigid model,
    for the motor gains) in ``world`` with ``actuator``'s joint law; BackendError naming the
    file if MuJoCo refuses it."""
    try:
        spec = mujoco.MjSpec.from_file(str(engine_urdf(robot)))
    except Exception as exc:
        raise BackendError(f"{urdf}: MuJoCo could not load the URDF: {exc}") from exc
    spec.compiler.fusestatic = False
    spec.option.timestep = world.physics_dt
    # The harness's explicit laws under Euler; MuJoCo's own velocity motor ('motor') under
    # implicitfast, which integrates the actuators' rate gain implicitly: stable at any gain.
    motor = actuator.model == "motor"
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST if motor else mujoco.mjtIntegrator.mjINT_EULER
    # No warm start: the state rollout returns (mjSTATE_FULLPHYSICS) holds no qacc_warmstart,
    # so with it an episode continued from its state is not the episode run straight through
    # (measured: 206 m apart after 8 s); without it they are bit-identical, and ~20 % faster here.
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_WARMSTART
    spec.option.gravity = world.gravity_vector()
    for joint in spec.joints:  # joint limits: MuJoCo's soft constraint, stiffer and more damped than its default
        joint.solref_limit = list(LIMIT_SOLREF)
        joint.solimp_limit = list(LIMIT_SOLIMP)
    base = spec.body(robot.base)
    if world.world == "3d":
        base.add_freejoint()
    spec.option.noslip_iterations = NOSLIP_ITERATIONS
    for geom in spec.geoms:
        geom.contype, geom.conaffinity = 1, 0
        geom.friction = [world.friction, 0.005, 0.0001]
        geom.solref = list(CONTACT_SOLREF)
    spec.worldbody.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0, 0, 1],
        contype=0,
        conaffinity=1,
        friction=[world.friction, 0.005, 0.0001],
        solref=list(CONTACT_SOLREF),
    )
    joints = robot.actuated
    kv = (
        MOTOR_CLOSURE * joint_inertia(rigid, joints) / world.physics_dt
        if motor
        else velocity_gains(actuator, rigid, joints, world)
    )
    for jname, kv_j in zip(joints, kv):
        joint = spec.joint(jname)
        lo, hi = joint.actfrcrange
        act = spec.add_actuator(name=f"act_{jname}", target=jname, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        if actuator.model in RATE_MODELS:
            act.set_to_velocity(kv=float(kv_j))
        else:
            act.set_to_position(kp=actuator.kp, kv=actuator.kd)
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [lo, hi]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    add_sensors(mujoco, spec, robot.base, joints, robot.subtree)
    try:
        return spec.compile()
    except Exception as exc:
        raise BackendError(f"{urdf}: MuJoCo could not compile the model: {exc}") from exc
