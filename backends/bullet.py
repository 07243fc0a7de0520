"""Bullet adapter (pybullet, DIRECT mode, one physics client per simulation).

- loadURDF with URDF_USE_INERTIA_FROM_FILE (otherwise Bullet recomputes inertia from
  the collision shapes); self-collision off (Bullet's default without
  URDF_USE_SELF_COLLISION); fixed base for the planar world (root link 'world').
- Hidden defaults set explicitly: time step (the physics step), linear and angular
  damping 0, joint damping 0, joint velocity clamp 100 rad/s, lateral friction on every
  link and the floor, restitution 0; the default velocity motors are released (force 0).
- The floor is a welded 100 x 100 x 1 m box with its top at z = 0 (as DART's), not a
  GEOM_PLANE: Bullet's plane contact misses an edge pivot at touchdown (conformance 'landing').
- Joint stops: erp (the Baumgarte factor of Bullet's non-contact constraints, here only the
  stops; contacts have contactERP) 0.2 -> STOP_ERP.
- Actuators: TORQUE_CONTROL at every physics step with the harness's torque law
  (backends.common.joint_torque) from that step's joint angles and rates.
- Quaternions come as x, y, z, w and are returned as w, x, y, z.
"""

from __future__ import annotations

import ctypes
import os
import sys
from pathlib import Path

import numpy as np

from robots.canonical import engine_urdf, inertial_frame

from .base import ActuatorSpec, BackendError, BackendUnavailable, JointInfo, ModelInfo, WorldSpec
from .common import FLOOR_SIZE, initial_lift, quat_from_matrices, quat_to_matrix
from .parallel import ParallelRollout
from .stepped import SteppedRollout

# Bullet corrects a stop's overshoot (up to one step's travel) with a velocity, erp x overshoot /
# dt, so a joint bounces off its stop by about erp x its approach speed: 14-19 % at the default
# 0.2 (conformance 'stop-impact': 5 % allowed, stops are inelastic). Less erp also corrects less
# of what 50 PGS iterations leave unconverged under a steady load: the biped standing facing
# 10 degrees downhill slid 0.30 / 0.56 / 0.81 / 1.96 mm at 0.2 / 0.05 / 0.03 / 0.01 (1 mm
# allowed; 200 iterations would halve the sag and double Bullet's cost). 0.03: a 2 % bounce.
STOP_ERP = 0.03


def _import():
    """pybullet, imported with its C-level "pybullet build time: ..." banner silenced
    (written to the process's stderr on import; the CLI's output is only its own)."""
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            os.dup2(null.fileno(), 2)
        import pybullet
    except ImportError as exc:  # pragma: no cover - depends on the machine
        raise BackendUnavailable("pybullet is not installed: pip install pybullet (into .venv)") from exc
    finally:
        ctypes.CDLL(None).fflush(None)  # C stdio may still hold the banner
        for fd, copy in zip((1, 2), saved):
            os.dup2(copy, fd)
            os.close(copy)
    return pybullet


class BulletBackend:
    name = "bullet"
    install_hint = "pip install pybullet"

    def version(self) -> str:
        from importlib.metadata import version

        _import()
        return version("pybullet")

    def load(self, urdf: Path, world: WorldSpec, actuator: ActuatorSpec, threads: int | None = None):
        return ParallelRollout.load(BulletSimulation, urdf, world, actuator, threads)


class BulletSimulation(SteppedRollout):
    def __init__(self, urdf: Path, world: WorldSpec, actuator: ActuatorSpec):
        self.p = _import()
        self._load(urdf, world, actuator)
        frame = inertial_frame(self.robot.links[self.robot.root]) if self.robot.root in self.robot.links else np.eye(4)
        self._root_offset = None if np.array_equal(frame, np.eye(4)) else np.linalg.inv(frame)  # link in inertial
        self._engine_file = str(engine_urdf(self.robot))  # written once, loaded at every episode
        self.client = self.p.connect(self.p.DIRECT)
        self._start_episode()

    def _start_episode(self, angles=None) -> None:
        p, c = self.p, self.client
        p.resetSimulation(physicsClientId=c)
        p.setPhysicsEngineParameter(
            fixedTimeStep=self.world_spec.physics_dt,
            numSubSteps=0,
            numSolverIterations=50,
            deterministicOverlappingPairs=1,
            erp=STOP_ERP,
            physicsClientId=c,
        )
        p.setGravity(*self.world_spec.gravity_vector(), physicsClientId=c)
        # The floor is a welded box, top face at z = 0 (as DART's), not Bullet's plane shape: its
        # convex-against-plane contact missed the edge pivot of an oblique landing (conformance
        # 'landing': a tall box turned 61 % past the rigid solution in 0.1 s; on the box, 4 %).
        half = [v / 2 for v in FLOOR_SIZE]
        shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=c)
        floor = p.createMultiBody(0, shape, basePosition=[0.0, 0.0, -half[2]], physicsClientId=c)
        # Bullet multiplies the two bodies' coefficients (measured: mu 0.3 on both slid as mu 0.09):
        # the floor's 1.0 leaves the contact at world.friction, set on the robot's links below.
        p.changeDynamics(floor, -1, lateralFriction=1.0, restitution=0.0, physicsClientId=c)
        fixed = self.robot.fixed_to_world or self.world_spec.world == "fixed"
        try:
            lift = initial_lift(self.robot, self.rigid, self.world_spec, angles)
            body = p.loadURDF(
                self._engine_file,
                basePosition=[0, 0, lift],
                useFixedBase=fixed,
                flags=p.URDF_USE_INERTIA_FROM_FILE | p.URDF_USE_IMPLICIT_CYLINDER,
                physicsClientId=c,
            )
        except p.error as exc:
            raise BackendError(f"{self.urdf}: Bullet could not load the URDF: {exc}") from None
        self.body = body
        names = {}
        for j in range(p.getNumJoints(body, physicsClientId=c)):
            info = p.getJointInfo(body, j, physicsClientId=c)
            names[info[1].decode()] = j
            names["link:" + info[12].decode()] = j
        self.motor_ids = [names[n] for n in self.joint_names]
        if angles is not None:
            for j, a in zip(self.motor_ids, angles):
                p.resetJointState(body, j, float(a), 0.0, physicsClientId=c)
        self._link_index = {k[5:]: v for k, v in names.items() if k.startswith("link:")}
        links = [-1] + list(range(p.getNumJoints(body, physicsClientId=c)))
        for link in links:
            p.changeDynamics(
                body,
                link,
                lateralFriction=self.world_spec.friction,
                restitution=0.0,
                linearDamping=0.0,
                angularDamping=0.0,
                jointDamping=0.0,
                maxJointVelocity=100.0,
                physicsClientId=c,
            )
        all_joints = list(range(p.getNumJoints(body, physicsClientId=c)))
        p.setJointMotorControlArray(
            body, all_joints, p.VELOCITY_CONTROL, forces=[0.0] * len(all_joints), physicsClientId=c
        )
        self.base_link = -1 if self.robot.base == self.robot.root else names["link:" + self.robot.base]
        subtree = [(-1 if n == self.robot.root else names["link:" + n]) for n in self.rigid.subtree]
        self.com_base = -1 in subtree  # the base link's COM comes from getBasePositionAndOrientation
        self.com_links = sorted(l for l in subtree if l >= 0)
        order = ([-1] if self.com_base else []) + self.com_links
        self.com_mass = np.array([p.getDynamicsInfo(body, l, physicsClientId=c)[0] for l in order])

    def _joint_state(self):
        states = self.p.getJointStates(self.body, self.motor_ids, physicsClientId=self.client)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def _torque(self, tau: np.ndarray) -> None:
        self.p.setJointMotorControlArray(
            self.body, self.motor_ids, self.p.TORQUE_CONTROL, forces=list(tau), physicsClientId=self.client
        )

    def _motor(self, rates: np.ndarray) -> None:
        """Bullet's own velocity motor: a constraint reaching the rate with at most the effort."""
        self.p.setJointMotorControlArray(
            self.body,
            self.motor_ids,
            self.p.VELOCITY_CONTROL,
            targetVelocities=list(rates),
            forces=list(self.effort),
            physicsClientId=self.client,
        )

    def _advance(self) -> None:
        self.p.stepSimulation(physicsClientId=self.client)

    def _push(self, force: np.ndarray) -> None:
        p, c = self.p, self.client
        com = (
            p.getBasePositionAndOrientation(self.body, physicsClientId=c)[0]
            if self.base_link == -1
            else p.getLinkState(self.body, self.base_link, physicsClientId=c)[0]
        )  # Bullet's frames are COM frames
        p.applyExternalForce(self.body, self.base_link, list(force), list(com), p.WORLD_FRAME, physicsClientId=c)

    def _read(self):
        p, c, body = self.p, self.client, self.body
        if self.base_link == -1:
            pos, orn = self._root_link_frame()
        else:
            st = p.getLinkState(body, self.base_link, physicsClientId=c)
            pos, orn = st[4], st[5]
        coms = [p.getBasePositionAndOrientation(body, physicsClientId=c)[0]] if self.com_base else []
        coms += [s[0] for s in p.getLinkStates(body, self.com_links, physicsClientId=c)]  # link COM positions
        com = self.com_mass @ np.array(coms) / self.com_mass.sum()
        return np.array(pos), np.array([orn[3], orn[0], orn[1], orn[2]]), com

    def _link_frames(self):
        p, c, body = self.p, self.client, self.body
        ids = [-1 if n == self.robot.root else self._link_index[n] for n in self.robot.subtree]
        states = iter(p.getLinkStates(body, [i for i in ids if i >= 0], physicsClientId=c))
        frames = [
            self._root_link_frame() if i < 0 else next(states)[4:6] for i in ids
        ]  # worldLinkFramePosition, worldLinkFrameOrientation (x, y, z, w)
        return (np.array([f[0] for f in frames]), np.array([[f[1][3], f[1][0], f[1][1], f[1][2]] for f in frames]))

    def _root_link_frame(self):
        """The root's link frame: Bullet gives the root's inertial frame (x, y, z, w)."""
        p, c = self.p, self.client
        pos, orn = p.getBasePositionAndOrientation(self.body, physicsClientId=c)
        if self._root_offset is None:
            return pos, orn
        R = quat_to_matrix(np.array([orn[3], orn[0], orn[1], orn[2]]))
        inv = self._root_offset
        q = quat_from_matrices(R @ inv[:3, :3])
        return tuple(np.asarray(pos) + R @ inv[:3, 3]), (q[1], q[2], q[3], q[0])

    def model_info(self) -> ModelInfo:
        p, c, body = self.p, self.client, self.body
        masses, inertias = {}, {}
        for j in range(-1, p.getNumJoints(body, physicsClientId=c)):
            name = self.robot.root if j == -1 else p.getJointInfo(body, j, physicsClientId=c)[12].decode()
            d = p.getDynamicsInfo(body, j, physicsClientId=c)
            if d[0] > 0:
                masses[name] = float(d[0])
                inertias[name] = tuple(sorted(float(v) for v in d[2]))
        joints = []
        for name, j in zip(self.joint_names, self.motor_ids):
            info = p.getJointInfo(body, j, physicsClientId=c)
            # Bullet gives the axis in the child's inertial frame; the URDF (and every other engine) in its
            # link frame.
            axis = inertial_frame(self.robot.links[self.robot.joint(name).child])[:3, :3] @ np.asarray(info[13], float)
            joints.append(
                JointInfo(name, tuple(float(v) for v in axis), float(info[8]), float(info[9]), float(info[10]))
            )
        return ModelInfo(masses, inertias, tuple(joints))

    def _close(self) -> None:
        if self.client is not None:
            self.p.disconnect(physicsClientId=self.client)
            self.client = None
