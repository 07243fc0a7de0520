"""ODE adapter: the harness's URDF model handed to a C shim that runs whole episodes.

- ODE 0.16 (Debian's libode, double precision), compiled into ``backends/ode/_shim``
  by the package's own build (setup.py, pkg-config). Called through ctypes once per
  population: the batch of episodes runs in C.
- Stepper: ``dWorldStep`` (the direct, deterministic solver). QuickStep is not offered:
  it shuffles constraints with ODE's global random generator and is known to be
  unreliable for legged robots on the ground.
- Actuators: the harness's torque law (backends.common.joint_torque) computed in C at
  every physics step and applied with ``dJointAddHingeTorque`` (hinge motors off); a
  command is held for world.substeps physics steps.
- Contacts: floor plane, ``dContactApprox1`` friction pyramid with mu = friction,
  restitution 0, world ERP 0.2 and CFM 1e-6, robot geoms against the floor only.
- Joint stops: dParamStopERP 0.2 -> STOP_ERP, dParamFudgeFactor 1 -> 0.
- Read-outs: the link frames of the robot's subtree are composed in C from each body's pose
  and the frame's fixed offset (the closed loop reads them at every control step: composing
  them in numpy and scipy there cost a tenth of its time).
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from robots.rigid import GEOM_KINDS, body_poses

from ..base import (
    Abandoned,
    ActuatorSpec,
    BackendError,
    JointInfo,
    ModelInfo,
    Policy,
    Termination,
    Trajectory,
    WorldSpec,
)
from ..common import (
    check_commands,
    check_forces,
    check_initial,
    initial_lift,
    load_robot,
    quat_from_matrices,
    quat_to_matrix,
    velocity_gains,
)
from ..episodes import Recording, policy_commands
from ..episodes import run as run_episodes
from ..parallel import ParallelRollout
from .binding import CHECKS, AbandonFlag, Model, lib, ptr

# dParamStopERP: ODE's default, the world's 0.2, corrects a stop's overshoot with a velocity that
# bounces the joint off it at 14 % of its approach speed (conformance 'stop-impact', 5 % allowed);
# at 0.01, 0.7 %. ODE's direct solver holds a loaded stop exactly either way (no sag).
STOP_ERP = 0.01
FUDGE = 0.0  # dParamFudgeFactor: ODE's default 1 makes a joint resting on a stop jump (docs: engines compared)


class OdeBackend:
    name = "ode"
    install_hint = "apt-get install -y libode-dev; pip install -e ."

    def version(self) -> str:
        return lib().gb_version().decode()

    def load(self, urdf: Path, world: WorldSpec, actuator: ActuatorSpec, threads: int | None = None):
        return ParallelRollout.load(OdeSimulation, urdf, world, actuator, threads)


class OdeSimulation:
    def __init__(self, urdf: Path, world: WorldSpec, actuator: ActuatorSpec):
        self._lib = lib()
        self.robot, self.rigid = load_robot(urdf, world)
        self.joint_names = self.robot.actuated
        self.dt, self.world, self.actuator = world.dt, world, actuator
        r = self.rigid
        self._keep = []
        m = Model()
        m.nbody, m.ngeom, m.njoint, m.nmotor = (
            len(r.body_mass),
            len(r.geom_body),
            len(r.joint_type),
            len(self.joint_names),
        )
        links = [r.body_names.index(n) for n in self.robot.subtree]  # the link frames read out, in C
        m.nlink = len(links)
        arrays = {
            "body_quat": quat_from_matrices(r.body_rot),
            "geom_quat": quat_from_matrices(r.geom_rot),
            "link_body": np.array(links, dtype=np.int32),
            "link_offset": r.link_offset[links],
            "link_quat": quat_from_matrices(r.link_rotation[links]),
        }
        meshes = [f"'{r.body_names[b]}'" for b, t in zip(r.geom_body, r.geom_type) if t == GEOM_KINDS["mesh"]]
        if meshes:
            raise BackendError(
                f"{urdf}: link {', '.join(sorted(set(meshes)))}: mesh collision is not supported by the "
                f"ODE shim (boxes, spheres, cylinders and capsules are; MuJoCo, Bullet and DART collide "
                f"meshes)"
            )
        for name in (
            "body_mass",
            "body_inertia",
            "body_pos",
            "body_quat",
            "body_com_weight",
            "link_body",
            "link_offset",
            "link_quat",
            "geom_body",
            "geom_type",
            "geom_size",
            "geom_pos",
            "geom_quat",
            "joint_type",
            "joint_parent",
            "joint_child",
            "joint_anchor",
            "joint_axis",
            "joint_lower",
            "joint_upper",
            "joint_effort",
            "joint_limited",
            "joint_motor",
        ):
            a = np.ascontiguousarray(arrays[name] if name in arrays else getattr(r, name))
            self._keep.append(a)
            setattr(m, name, ptr(a))
        m.base_body = r.base_body
        m.dt, m.friction, m.kp, m.kd = world.physics_dt, world.friction, actuator.kp, actuator.kd
        m.substeps = world.substeps
        gains = np.ascontiguousarray(velocity_gains(actuator, r, self.joint_names, world))
        self._keep.append(gains)
        m.motor_gain = ptr(gains)
        m.gravity[:] = list(world.gravity_vector())
        m.model = {"velocity": 0, "spring": 1, "motor": 2}[actuator.model]
        m.fudge = FUDGE
        m.stop_erp = STOP_ERP
        m.weld_base = 1 if world.world == "fixed" else 0
        code = self._lib.gb_check(ctypes.byref(m))
        if code:
            raise BackendError(f"{urdf}: the ODE shim refuses the model: {CHECKS.get(code, code)}")
        self._model = m
        self.abandon = AbandonFlag(m)  # Evaluator.abort: the batch in progress stops before its next episode

    def model_info(self) -> ModelInfo:
        """Read back from the bodies and joints ODE built (gb_info), not from the model handed
        to it: masses, principal inertias, each actuated joint's axis (in its link's frame at the
        zero pose) and stops; the effort is the clip of the shim's own torque law."""
        r, J = self.rigid, len(r_names := self.rigid.body_names)
        episode = self._lib.gb_begin(ctypes.byref(self._model))
        if not episode:
            raise BackendError(f"ODE could not build the model: {self._last_error()}")
        nj = len(r.joint_type)
        mass, inertia, quat = np.empty(J), np.empty((J, 3, 3)), np.empty((J, 4))
        axis, lower, upper = np.empty((nj, 3)), np.empty(nj), np.empty(nj)
        try:
            self._lib.gb_info(episode, ptr(mass), ptr(inertia), ptr(quat), ptr(axis), ptr(lower), ptr(upper))
        finally:
            self._lib.gb_end(episode)
        masses = {n: float(m) for n, m in zip(r_names, mass)}
        inertias = {n: tuple(float(v) for v in sorted(np.linalg.eigvalsh(I))) for n, I in zip(r_names, inertia)}
        joints = []
        for name in self.joint_names:
            j = r.joint_names.index(name)
            child = r.joint_child[j]  # ODE's axes are in the world: in the child link's frame at q = 0
            link = axis[j] @ (quat_to_matrix(quat[child]) @ r.link_rotation[child])
            joints.append(
                JointInfo(
                    name, tuple(float(v) for v in link), float(lower[j]), float(upper[j]), float(r.joint_effort[j])
                )
            )
        return ModelInfo(masses, inertias, tuple(joints))

    def rollout(
        self,
        commands: np.ndarray,
        record_links: bool = False,
        termination: Termination | None = None,
        forces: np.ndarray | None = None,
        initial: np.ndarray | None = None,
    ) -> Trajectory:
        cmd = check_commands(commands, len(self.joint_names))
        B, T, J = cmd.shape
        push = check_forces(forces, B, T)
        init_pos = init_quat = None
        posed = check_initial(initial, B, J)
        if posed is not None:
            init_pos, init_quat = self._poses(posed)
        pos = np.empty((B, T + 1, 3))
        quat = np.empty((B, T + 1, 4))
        com = np.empty((B, T + 1, 3))
        q = np.empty((B, T + 1, J))
        status = np.zeros(B, dtype=np.int32)
        ended = np.zeros(B, dtype=np.int32)
        m = self._model
        m.terminate = int(termination is not None)
        if termination is not None:
            m.com_fraction, m.cos_tilt = termination.com_fraction, termination.cos_tilt
        L = self._model.nlink
        links = np.empty((B, T + 1, L, 3)) if record_links else None
        lquat = np.empty((B, T + 1, L, 4)) if record_links else None
        rc = self._lib.gb_rollout(
            ctypes.byref(self._model),
            B,
            T,
            ptr(cmd),
            ptr(pos),
            ptr(quat),
            ptr(com),
            ptr(q),
            ptr(status),
            None if links is None else ptr(links),
            None if lquat is None else ptr(lquat),
            ptr(ended),
            None if push is None else ptr(push),
            None if init_pos is None else ptr(init_pos),
            None if init_quat is None else ptr(init_quat),
        )
        if rc == -2:
            raise Abandoned("batch abandoned")
        if rc != 0:
            raise BackendError(f"ODE could not start an episode: {self._last_error()}")
        diverged = status != 0
        reasons = [self._last_error() if s == 2 else "non-finite state" if s else "" for s in status]
        return Trajectory(
            self.dt,
            pos,
            quat,
            com,
            q,
            diverged,
            reasons,
            self.robot.subtree if record_links else (),
            links,
            lquat,
            ended.astype(np.int64),
        )

    def _poses(self, posed: np.ndarray) -> tuple:
        """(B, nbody, 3) and (B, nbody, 4): every body placed by the kinematics at each pose,
        lifted to stand on the floor (set in C before the first sample)."""
        poses = [
            body_poses(
                self.robot,
                self.rigid,
                dict(zip(self.joint_names, map(float, a))),
                initial_lift(self.robot, self.rigid, self.world, a),
            )
            for a in posed
        ]
        return (
            np.ascontiguousarray([p for p, _ in poses]),
            np.ascontiguousarray(quat_from_matrices(np.array([R for _, R in poses]))),
        )

    def closed_loop(
        self,
        policy: Policy,
        batch: int,
        steps: int,
        termination: Termination | None = None,
        forces: np.ndarray | None = None,
        initial: np.ndarray | None = None,
    ) -> Trajectory:
        """The batch in lockstep through the shim's stepping calls: per control step one
        gb_read_many and one gb_step_many for the running episodes (a control step of
        world.substeps physics steps in C, the push of ``forces`` on the base when not zero, as
        gb_rollout), and one policy call for all of them; ``initial`` poses each episode by gb_pose."""
        B, T, J, L = batch, steps, len(self.joint_names), len(self.robot.subtree)
        push = check_forces(forces, B, T)
        posed = check_initial(initial, B, J)
        init_pos, init_quat = self._poses(posed) if posed is not None else (None, None)
        rec = Recording.empty(B, T, J, L, True)
        eps = [self._lib.gb_begin(ctypes.byref(self._model)) for _ in range(B)]

        def start(rows):
            if not all(eps):
                raise BackendError(f"ODE could not start an episode: {self._last_error()}")
            for b in rows if posed is not None else ():
                self._lib.gb_pose(eps[b], ptr(init_pos[b]), ptr(init_quat[b]))

        # Read-out buffers and the handle array made once per batch, refilled while the same
        # episodes run (all of them until one ends): per control step, only the two calls.
        bufs = [np.empty((B, *shape)) for shape in ((3,), (4,), (3,), (J,), (L, 3), (L, 4))]
        bptr = [ptr(a) for a in bufs]
        held = {"rows": None, "handles": None}

        def handles(rows):
            if held["rows"] is None or not np.array_equal(held["rows"], rows):
                held["rows"], held["handles"] = rows.copy(), (ctypes.c_void_p * len(rows))(*[eps[b] for b in rows])
            return held["handles"]

        def read(rows, t):
            n = len(rows)
            self._lib.gb_read_many(handles(rows), n, *bptr)
            for a, out in zip(bufs, (rec.pos, rec.quat, rec.com, rec.q, rec.links, rec.lquat)):
                out[rows, t] = a[:n]

        def advance(rows, t, cmd):
            f = None if push is None else np.ascontiguousarray(push[rows, t])
            self._lib.gb_step_many(handles(rows), len(rows), ptr(cmd), None if f is None else ptr(f))

        try:
            commands = policy_commands(policy, J)
            run_episodes(rec, [np.arange(B)], start, read, advance, commands, termination, self.abandon)
        finally:
            for e in eps:
                if e:
                    self._lib.gb_end(e)
        return rec.trajectory(self.dt, self.robot.subtree)

    def _last_error(self) -> str:
        """ODE's message of the last error in this thread (the shim's handler keeps it)."""
        return self._lib.gb_last_error().decode(errors="replace").strip() or "no message from ODE"

    def bare_rollout(self, commands: np.ndarray) -> None:
        """The shim stepping the same episodes, reading joint angles only (speed baseline)."""
        self._model.bare = 1
        try:
            self.rollout(commands)
        finally:
            self._model.bare = 0

    def close(self) -> None:
        self._keep = []
