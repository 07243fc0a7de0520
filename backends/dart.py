"""DART adapter (dartpy 6.20).

- ``DartLoader().parseSkeleton`` (it returns None on failure: reported as an error
  naming the file); the root gets a FreeJoint for '3d'; a root link named 'world'
  keeps the URDF's planar carriage.
- Position limits enforced (``setLimitEnforcement(True)``: DART parses but ignores them
  by default). Actuated joints are FORCE actuators given the harness's torque law
  (backends.common.joint_torque, capped at the URDF effort) at every physics step.
  Passive joints are PASSIVE.
- Every episode gets a freshly built world: ``World.reset()`` keeps state that made an
  episode depend on the previous one in the batch.
- Ground: a welded box skeleton, top face at z = 0. Collision detector FCL (DART's
  default) for robots of boxes; DART's Bullet detector when any collision shape is round
  or a mesh (FCL lets a lying cylinder sink into the ground). Self-collision off, friction on
  every body node and the ground, restitution 0. Semi-implicit Euler with DART's LCP (Dantzig) solver.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from robots.canonical import engine_urdf

from .base import ActuatorSpec, BackendError, BackendUnavailable, JointInfo, ModelInfo, WorldSpec
from .common import FLOOR_SIZE, initial_lift
from .parallel import ParallelRollout
from .stepped import SteppedRollout


def _import():
    try:
        import dartpy
    except ImportError as exc:  # pragma: no cover - depends on the machine
        raise BackendUnavailable("dartpy is not installed: pip install dartpy (into .venv)") from exc
    return dartpy


class DartBackend:
    name = "dart"
    install_hint = "pip install dartpy"

    def version(self) -> str:
        return _import().__version__

    def load(self, urdf: Path, world: WorldSpec, actuator: ActuatorSpec, threads: int | None = None):
        return ParallelRollout.load(DartSimulation, urdf, world, actuator, threads)


class DartSimulation(SteppedRollout):
    def __init__(self, urdf: Path, world: WorldSpec, actuator: ActuatorSpec):
        self.dart = _import()
        self._load(urdf, world, actuator)
        self._engine_file = str(engine_urdf(self.robot, omit=("capsule",)))  # urdfdom has no capsule
        # FCL (DART's default, kept for boxes) lets a cylinder lying on the ground sink
        # (measured: 14 mm in 1 s); DART's Bullet detector holds it at its radius.
        self._bullet_detector = any(sh.kind != "box" for link in self.robot.links.values() for sh in link.shapes)
        self._build()
        # The dof that raises the robot for a posed start: the free joint's z, or the planar
        # carriage's vertical slide (the 'fixed' world never rises).
        self._vertical_dof = (
            5
            if self.world_spec.world == "3d"
            else next(
                (
                    self.skel.getJoint(n).getIndexInSkeleton(0)
                    for n in self.robot.passive
                    if self.robot.joint(n).type == "prismatic" and abs(self.robot.joint(n).axis[2]) > 0.99
                ),
                0,
            )
        )

    def _build(self) -> None:
        dart = self.dart
        loader = dart.utils.DartLoader()
        if self.world_spec.world == "fixed":
            options = loader.getOptions()
            options.mDefaultRootJointType = dart.utils.DartLoader.RootJointType.FIXED
            loader.setOptions(options)
        skel = loader.parseSkeleton(self._engine_file)
        if skel is None:
            raise BackendError(f"{self.urdf}: DART's URDF loader rejected the file (it names no element)")
        self._add_capsules(skel)
        world = dart.simulation.World()
        world.setTimeStep(self.world_spec.physics_dt)
        world.setGravity(self.world_spec.gravity_vector())
        mu = self.world_spec.friction
        for i in range(skel.getNumBodyNodes()):
            self._surface(skel.getBodyNode(i), mu)
        for i in range(skel.getNumJoints()):
            j = skel.getJoint(i)
            j.setLimitEnforcement(True)
            if j.getName() in self.joint_names:
                # FORCE: the harness's torque law; SERVO: DART's own velocity motor, a constraint
                # reaching the commanded rate within the force limits (model 'motor')
                servo = self.actuator.model == "motor"
                j.setActuatorType(dart.dynamics.ActuatorType.SERVO if servo else dart.dynamics.ActuatorType.FORCE)
                effort = self.robot.limits[self.joint_names.index(j.getName())][2]
                j.setForceLowerLimit(0, -effort)
                j.setForceUpperLimit(0, effort)
            else:
                j.setActuatorType(dart.dynamics.ActuatorType.PASSIVE)
        skel.setSelfCollisionCheck(False)
        if self._bullet_detector:
            world.getConstraintSolver().setCollisionDetector(dart.collision.BulletCollisionDetector())
        world.addSkeleton(skel)
        world.addSkeleton(self._ground(mu))
        self.skel, self.world = skel, world
        self.dofs = [skel.getJoint(n).getIndexInSkeleton(0) for n in self.joint_names]
        self.base_bn = skel.getBodyNode(self.robot.base)
        self.com_bns = [skel.getBodyNode(n) for n in self.rigid.subtree]
        self.com_mass = np.array([bn.getMass() for bn in self.com_bns])
        # Standing pose: zero joints, lifted like every other engine.
        q0 = np.zeros(skel.getNumDofs())
        if self.robot.fixed_to_world or self.world_spec.world == "fixed":
            root = skel.getJoint(0)
            T = root.getTransformFromParentBodyNode()
            T.set_translation(T.translation() + np.array([0, 0, self.rigid.lift]))
            root.setTransformFromParentBodyNode(T)
        else:
            q0[5] = self.rigid.lift  # FreeJoint: rotation vector, then translation
        self.q0 = q0
        self._cmd = np.zeros(skel.getNumDofs())

    def _add_capsules(self, skel) -> None:
        """The robot's capsules, which neither urdfdom nor DART's FCL detector collides, as
        the union they are: a cylinder and a sphere at each end (the same surface)."""
        dart = self.dart
        for name, link in self.robot.links.items():
            for shape in link.shapes:
                if shape.kind != "capsule":
                    continue
                r, h = shape.radius, shape.length
                parts = [(dart.dynamics.CylinderShape(r, h), 0.0)] if h > 0 else []
                parts += [(dart.dynamics.SphereShape(r), z) for z in (-h / 2, h / 2)]
                for part, z in parts:
                    node = skel.getBodyNode(name).createShapeNode(part)
                    node.createCollisionAspect()
                    node.createDynamicsAspect()
                    offset = np.eye(4)
                    offset[2, 3] = z
                    T = dart.math.Isometry3()
                    T.set_matrix(shape.origin @ offset)
                    node.setRelativeTransform(T)

    def _ground(self, mu: float):
        dart = self.dart
        ground = dart.dynamics.Skeleton("ground")
        _, body = ground.createWeldJointAndBodyNodePair()
        shape = dart.dynamics.BoxShape(list(FLOOR_SIZE))
        node = body.createShapeNode(shape)
        node.createCollisionAspect()
        node.createDynamicsAspect()
        T = dart.math.Isometry3()
        T.set_translation([0, 0, -FLOOR_SIZE[2] / 2])
        node.setRelativeTransform(T)
        self._surface(body, mu)
        return ground

    @staticmethod
    def _surface(body, mu: float) -> None:
        """Friction and restitution live on the collision shape nodes' dynamics aspects."""
        for i in range(body.getNumShapeNodes()):
            node = body.getShapeNode(i)
            if node.hasDynamicsAspect():
                aspect = node.getDynamicsAspect()
                aspect.setFrictionCoeff(mu)
                aspect.setRestitutionCoeff(0.0)

    def _start_episode(self, angles=None) -> None:
        # A fresh world per episode (1 ms): World.reset() keeps solver and collision state, and an
        # episode then depended on the one before it (0.24 rad after 3 s, measured).
        self._build()
        q0 = self.q0
        if angles is not None:
            q0 = q0.copy()
            q0[self.dofs] = angles
            rise = initial_lift(self.robot, self.rigid, self.world_spec, angles) - self.rigid.lift
            q0[self._vertical_dof] += rise
        self.skel.setPositions(q0)
        self.skel.setVelocities(np.zeros_like(self.q0))
        self.skel.resetCommands()

    def _joint_state(self):
        return self.skel.getPositions()[self.dofs], self.skel.getVelocities()[self.dofs]

    def _torque(self, tau: np.ndarray) -> None:
        self._cmd[self.dofs] = tau
        self.skel.setForces(self._cmd)

    def _motor(self, rates: np.ndarray) -> None:
        self._cmd[self.dofs] = rates
        self.skel.setCommands(self._cmd)

    def _advance(self) -> None:
        self.world.step()  # also clears the commands and external forces

    def _push(self, force: np.ndarray) -> None:
        self.base_bn.setExtForce(np.asarray(force, float), self.base_bn.getLocalCOM(), False, True)

    def _read(self):
        T = self.base_bn.getWorldTransform()
        com = sum(m * bn.getCOM() for m, bn in zip(self.com_mass, self.com_bns)) / self.com_mass.sum()
        return np.array(T.translation()), _wxyz(T.quaternion()), np.asarray(com)

    def _link_frames(self):
        T = [self.skel.getBodyNode(n).getWorldTransform() for n in self.robot.subtree]
        return np.array([t.translation() for t in T]), np.array([_wxyz(t.quaternion()) for t in T])

    def model_info(self) -> ModelInfo:
        masses, inertias = {}, {}
        for i in range(self.skel.getNumBodyNodes()):
            bn = self.skel.getBodyNode(i)
            masses[bn.getName()] = float(bn.getMass())
            inertias[bn.getName()] = tuple(sorted(np.linalg.eigvalsh(bn.getInertia().getMoment())))
        joints = []
        for name in self.joint_names:
            j = self.skel.getJoint(name)
            axis = j.getAxis() if hasattr(j, "getAxis") else np.zeros(3)
            joints.append(
                JointInfo(
                    name,
                    tuple(float(v) for v in axis),
                    float(j.getPositionLowerLimit(0)),
                    float(j.getPositionUpperLimit(0)),
                    float(j.getForceUpperLimit(0)),
                )
            )
        return ModelInfo(masses, inertias, tuple(joints))

    def _close(self) -> None:
        self.world = None


def _wxyz(q) -> np.ndarray:
    """Eigen's quaternion (DART's own conversion of its rotation, 2 us; scipy's takes 80 us
    per call, too slow for every step) as w, x, y, z with w >= 0."""
    v = np.array([q.w(), q.x(), q.y(), q.z()])
    return -v if v[0] < 0 else v
