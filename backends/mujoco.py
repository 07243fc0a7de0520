"""MuJoCo adapter: URDF through MjSpec, population rollouts with mujoco.rollout, closed loops
on mujoco.batch (one native call per control step), split over worker processes; the model
is built by backends.mujoco_model.

- The URDF importer welds the root to the world; for the '3d' world a free joint is
  added to the root body before compiling. A root link named 'world' becomes the
  world body, so the planar carriage of the URDF is kept as is.
- Actuators are built here (the importer makes none) to give the harness's torque law
  (backends.common.joint_torque): the spring is a position servo kp (ctrl - q) - kd qdot,
  the velocity law a velocity servo kv_j (ctrl - qdot), both clipped to the joint's URDF
  effort (forcerange). The URDF velocity limit is not enforced by MuJoCo.
- Integrator Euler, physics step world.physics_dt, each control held for world.substeps
  steps: with Euler MuJoCo applies the actuators' velocity terms explicitly, as the other
  three engines do (implicitfast would integrate kd qdot implicitly: a different law once
  the torque is clipped, where MuJoCo drops the implicit term).
- Warm start off (see below), so that an episode can be rolled out in chunks.
- Robot geoms collide only with the floor (contype 1 / conaffinity 0 on the robot).
- Divergence: MuJoCo resets the data to the model's initial state when accelerations
  or positions blow up (with a warning); a reset shows as a sample whose time is not
  t dt (or sample 0 differing from the standing state's sensors); the episode is NaN from
  there and reported as diverged, as are non-finite samples.
"""

from __future__ import annotations

import os
import threading
from pathlib import Path

import numpy as np

from .base import (
    ActuatorSpec,
    BackendError,
    BackendUnavailable,
    JointInfo,
    ModelInfo,
    Policy,
    Termination,
    Trajectory,
    WorldSpec,
    check_abandon,
)
from .common import (
    check_commands,
    check_forces,
    check_initial,
    hold_after,
    initial_lift,
    is_down,
    load_robot,
)
from .episodes import Recording, policy_commands
from .episodes import run as run_episodes
from .mujoco_model import build_model
from .mujoco_sensors import COM, COM_Z, POS, QUAT, joint_slices
from .parallel import ParallelRollout

CHUNK = 100  # control steps per rollout call


def _import():
    try:
        import mujoco
        from mujoco import rollout
    except ImportError as exc:  # pragma: no cover - depends on the machine
        raise BackendUnavailable("MuJoCo is not installed: pip install mujoco (into .venv)") from exc
    return mujoco, rollout


class MujocoBackend:
    name = "mujoco"
    install_hint = "pip install mujoco"

    def version(self) -> str:
        mujoco, _ = _import()
        return mujoco.__version__

    def load(self, urdf: Path, world: WorldSpec, actuator: ActuatorSpec, threads: int | None = None):
        """The open loop on ``threads`` native threads (``mujoco.rollout``); the closed loop, whose
        policy runs in Python between control steps, over as many worker processes, each with
        its share of the batch and of the policy (backends.parallel)."""
        inner = MujocoSimulation(Path(urdf), world, actuator, threads)
        return ParallelRollout.load(MujocoWorker, urdf, world, actuator, threads, inner)


class MujocoSimulation:
    native_open_loop = True  # rollout is a batch on native threads (backends.parallel leaves it here)

    def __init__(self, urdf: Path, world: WorldSpec, actuator: ActuatorSpec, threads: int | None):
        mujoco, rollout = _import()
        self._mj = mujoco
        self.abandon = threading.Event()  # set from another thread: a batch stops at its next rollout call
        self.robot, rigid = load_robot(urdf, world)
        self._rigid = rigid  # its lift: the same standing start as every other engine
        self.model = build_model(mujoco, self.robot, rigid, urdf, world, actuator)
        self.joint_names = self.robot.actuated
        self.dt = world.dt
        self.substeps = world.substeps
        self.world = world
        self._nthread = threads or os.cpu_count() or 1
        self._datas = [mujoco.MjData(self.model) for _ in range(self._nthread)]
        self._data = mujoco.MjData(self.model)
        self._pool = rollout.Rollout(nthread=self._nthread if self._nthread > 1 else 0)
        self._sims = None  # the closed loop's mujoco.batch.Batch (_batch)
        self._spec_state = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self._initial_state, self._sensors0 = self._standing_state()
        self._initial_row = self._integration_state(self._initial_state)  # the closed loop's start, as a batch row

    # -- set-up -------------------------------------------------------------
    def _standing_state(self, angles=None) -> tuple[np.ndarray, np.ndarray]:
        """Zero joint angles (or ``angles``, motor order), lifted as robots.rigid computes it
        for every engine (the lowest collision point 1 mm above the floor, plus the world's
        drop): the state, and the sensors it reads (what sample 0 of the episode must read)."""
        mj, m, d = self._mj, self.model, self._data
        mj.mj_resetData(m, d)
        lift = self._rigid.lift
        if angles is not None:
            for name, a in zip(self.joint_names, angles):
                d.qpos[m.jnt_qposadr[m.joint(name).id]] = a
            lift = initial_lift(self.robot, self._rigid, self.world, angles)
        if self.world.world == "3d":
            d.qpos[2] += lift
        elif self.world.world == "fixed":
            if angles is None:  # the model's own welded height, set once
                m.body_pos[m.body(self.robot.base).id][2] += lift
        else:
            jz = self._vertical_slide()
            d.qpos[m.jnt_qposadr[jz]] += lift
        mj.mj_forward(m, d)
        state = np.empty(mj.mj_stateSize(m, self._spec_state))
        mj.mj_getState(m, d, state, self._spec_state)
        return state, d.sensordata.copy()

    def _vertical_slide(self) -> int:
        mj, m = self._mj, self.model
        for j in range(m.njnt):
            if m.jnt_type[j] == mj.mjtJoint.mjJNT_SLIDE and np.allclose(np.abs(m.jnt_axis[j]), [0, 0, 1]):
                return j
        raise BackendError("planar world: no vertical prismatic joint found in the URDF")

    # -- read-back ----------------------------------------------------------
    def model_info(self) -> ModelInfo:
        m, mj = self.model, self._mj
        masses, inertias = {}, {}
        for b in range(1, m.nbody):
            name = mj.mj_id2name(m, mj.mjtObj.mjOBJ_BODY, b)
            masses[name] = float(m.body_mass[b])
            inertias[name] = tuple(sorted(float(v) for v in m.body_inertia[b]))
        joints = []
        for jname in self.joint_names:
            j = m.joint(jname)
            a = m.actuator(f"act_{jname}")
            joints.append(
                JointInfo(
                    jname, tuple(float(v) for v in j.axis), float(j.range[0]), float(j.range[1]), float(a.forcerange[1])
                )
            )
        return ModelInfo(masses, inertias, tuple(joints))

    # -- batch path ---------------------------------------------------------
    def rollout(
        self,
        commands: np.ndarray,
        record_links: bool = False,
        termination: Termination | None = None,
        forces: np.ndarray | None = None,
        initial: np.ndarray | None = None,
    ) -> Trajectory:
        """``mujoco.rollout`` over the batch, CHUNK control steps per call (warm start is off,
        so a chunked episode is bit-identical to one run straight through); with a
        termination, each call takes only the episodes still up. Raises Abandoned before the
        next call once ``abandon`` is set (from another thread: an interrupt)."""
        cmd = check_commands(commands, len(self.joint_names))
        B, T, J = cmd.shape
        k, S = self.substeps, T + 1
        push = check_forces(forces, B, T)
        posed = check_initial(initial, B, J)
        spec = self._mj.mjtState.mjSTATE_CTRL
        if push is not None:  # the base body's xfrc_applied (at its centre of mass, world frame) beside ctrl
            spec = spec | self._mj.mjtState.mjSTATE_XFRC_APPLIED
            wrench = np.zeros((B, T, self.model.nbody, 6))
            wrench[:, :, self.model.body(self.robot.base).id, :3] = push
            cmd = np.concatenate([cmd, wrench.reshape(B, T, -1)], axis=2)
        # Sample t is the sensors of the state after t k physics steps, which MuJoCo records at
        # the start of step t k + 1: samples 0..T take (T + 1) k steps (the last command held).
        sensors = np.empty((B, S, self.model.nsensordata))
        state = np.empty((B, S, self._initial_state.size))  # state[:, t]: after (t + 1) k steps
        current = np.repeat(self._initial_state[None, :], B, axis=0)
        sensors0 = np.repeat(self._sensors0[None, :], B, axis=0)
        if posed is not None:
            for b in range(B):
                current[b], sensors0[b] = self._standing_state(posed[b])
        active, ended = np.arange(B), np.full(B, T)
        for start in range(0, S, CHUNK):
            check_abandon(self.abandon)
            stop = min(S, start + CHUNK)
            control = np.repeat(cmd[active][:, np.minimum(np.arange(start, stop), T - 1)], k, axis=1)
            s, y = self._pool.rollout(
                self.model, self._datas, current[active], control, nstep=(stop - start) * k, control_spec=int(spec)
            )
            sensors[active, start:stop], state[active, start:stop] = y[:, ::k], s[:, k - 1 :: k]
            current[active] = s[:, -1]
            if termination is not None:
                down = is_down(y[:, ::k, COM_Z], sensors[active, :1, COM_Z], y[:, ::k, QUAT], termination)
                hit = down.any(axis=1)
                ended[active[hit]] = start + np.argmax(down[hit], axis=1)
                active = active[~hit]
            if not len(active):
                break
        times = np.concatenate([np.zeros((B, 1)), state[:, :-1, 0]], axis=1)  # state[:, t]: after sample t's step
        return self._finish(sensors, times, ended, record_links, sensors0)

    def closed_loop(
        self,
        policy: Policy,
        batch: int,
        steps: int,
        termination: Termination | None = None,
        forces: np.ndarray | None = None,
        initial: np.ndarray | None = None,
    ) -> Trajectory:
        """The batch in lockstep on ``mujoco.batch`` (one persistent MjData per episode, stepped on
        the thread pool in native code): per control step the policy reads every running
        episode's sample, and one call advances them all the substeps and computes the position-
        and velocity-dependent stages at the new state (mjSTAGE_VEL, what ``mj_step1`` computes),
        which holds the sensors of the state after the substeps as ``rollout`` reads them at the
        start of the next step, and from which the next step continues. The physics of ``mj_step``
        exactly, without the discarded extra step per control step a ``rollout`` call needs to read
        them. ``forces`` and ``initial`` as ``rollout``'s. Raises Abandoned at the next control
        step once ``abandon`` is set (from another thread: an interrupt)."""
        mj, m = self._mj, self.model
        B, T, k, J = batch, steps, self.substeps, len(self.joint_names)
        push = check_forces(forces, B, T)
        posed = check_initial(initial, B, J)
        sims = self._batch(B)
        ctrl, xfrc, clock_now, sensed = (sims.bind(f) for f in ("ctrl", "xfrc_applied", "time", "sensordata"))
        sensors = np.empty((B, T + 1, m.nsensordata))
        clock = np.zeros((B, T + 1))  # each sample's simulation time (_finish's reset test)
        sensors[:, 0] = self._sensors0
        q, _, link_cols = joint_slices(J)
        frames = sensors[:, :, link_cols].reshape(B, T + 1, len(self.robot.subtree), 7)
        assert np.may_share_memory(frames, sensors)  # views: what advance writes, the loop reads
        rec = Recording(  # and the loop's divergence marks land in the sensors
            sensors[:, :, POS],
            sensors[:, :, QUAT],
            sensors[:, :, COM],
            sensors[:, :, q],
            frames[..., :3],
            frames[..., 3:],
        )
        base = m.body(self.robot.base).id

        def start(rows):
            sims.reset(rows, stage=mj.mjtStage.mjSTAGE_NONE)  # ctrl and xfrc_applied too
            sims.state[rows] = self._initial_row
            for b in rows if posed is not None else ():
                state, sensors[b, 0] = self._standing_state(posed[b])
                sims.state[b] = self._integration_state(state)
            sims.forward(rows, stage=mj.mjtStage.mjSTAGE_VEL)

        def advance(rows, t, cmd):
            ctrl[rows] = cmd
            if push is not None:  # the base body's xfrc_applied, held for the substeps as rollout's
                xfrc[rows, base, :3] = push[rows, t]
            sims.step(rows, nstep=k, stage=mj.mjtStage.mjSTAGE_VEL)
            sensors[rows, t + 1] = sensed[rows]
            clock[rows, t + 1] = clock_now[rows]

        def nothing(*_):  # sample 0 is the standing state's; sample t + 1 is advance's
            pass

        commands = policy_commands(policy, J)
        run_episodes(rec, [np.arange(B)], start, nothing, advance, commands, termination, self.abandon)
        return self._finish(sensors, clock, rec.ended, True, sensors[:, 0].copy())

    def _batch(self, n: int):
        """The closed loop's ``mujoco.batch.Batch`` of n persistent simulations, kept for the next
        batch of the same size (a population's, generation after generation)."""
        if self._sims is None or self._sims.nsim != n:
            from mujoco import batch

            self._sims = batch.Batch(self.model, n, nthread=self._nthread, persistent=True)
        return self._sims

    def _integration_state(self, full: np.ndarray) -> np.ndarray:
        """A mjSTATE_FULLPHYSICS state as the row a ``mujoco.batch`` simulation is (mjSTATE_INTEGRATION)."""
        mj, m, d = self._mj, self.model, self._data
        mj.mj_resetData(m, d)
        mj.mj_setState(m, d, full, self._spec_state)
        spec = mj.mjtState.mjSTATE_INTEGRATION
        row = np.empty(mj.mj_stateSize(m, spec))
        mj.mj_getState(m, d, row, spec)
        return row

    def _finish(
        self,
        sensors: np.ndarray,
        times: np.ndarray,
        ended: np.ndarray,
        record_links: bool,
        sensors0: np.ndarray | None = None,
    ) -> Trajectory:
        """Hold after the ends, detect MuJoCo's resets and non-finite samples, split the sensors;
        ``times`` (B, S): the simulation time of each sample up to its episode's end."""
        B, S, _ = sensors.shape
        J = len(self.joint_names)
        hold_after([sensors], ended)
        # MuJoCo resets unstable data (to time 0) within a step: sample t's time is then not
        # t dt; its sensors may already be the reset model's. A reset in the very first step
        # shows as sample 0 differing from the standing state's sensors.
        t = np.arange(S)
        back = (np.abs(times - t * self.dt) > 0.5 * self.world.physics_dt) & (t[None] <= ended[:, None])
        back[:, 0] = np.any(sensors[:, 0] != (self._sensors0 if sensors0 is None else sensors0), axis=1)
        reset = back.any(axis=1)
        for b in np.flatnonzero(reset):
            sensors[b, max(0, np.argmax(back[b]) - 1) :] = np.nan
        with np.errstate(invalid="ignore"):
            finite = np.all(np.isfinite(sensors), axis=(1, 2))
        diverged = reset | ~finite
        reasons = [
            "engine reset (unstable)" if r else ("non-finite state" if not f else "") for r, f in zip(reset, finite)
        ]
        links = quats = None
        if record_links:
            frames = sensors[:, :, joint_slices(J)[2]].reshape(B, S, len(self.robot.subtree), 7)
            links, quats = frames[..., :3], frames[..., 3:]
        return Trajectory(
            dt=self.dt,
            base_pos=sensors[:, :, POS],
            base_quat=sensors[:, :, QUAT],
            com=sensors[:, :, COM],
            joint_pos=sensors[:, :, joint_slices(J)[0]],
            diverged=diverged,
            reasons=reasons,
            link_names=self.robot.subtree if record_links else (),
            link_pos=links,
            link_quat=quats,
            ended=ended,
        )

    def bare_rollout(self, commands: np.ndarray) -> None:
        """The engine alone: mujoco.rollout of the same model and controls (each held for the
        substeps), CHUNK control steps per call as in ``rollout``, no read-out processing.
        The speed baseline of ``gaitbench bench``."""
        B, T, _ = commands.shape
        current = np.repeat(self._initial_state[None, :], B, axis=0)
        for start in range(0, T, CHUNK):
            control = np.repeat(commands[:, start : start + CHUNK], self.substeps, axis=1)
            s, _ = self._pool.rollout(self.model, self._datas, current, control, nstep=control.shape[1])
            current = s[:, -1]

    def close(self) -> None:
        if self._pool is not None:
            self._pool.close()
            self._pool = None


class MujocoWorker(MujocoSimulation):
    """A closed-loop worker process's simulation: one thread (the processes are the parallelism)."""

    def __init__(self, urdf: Path, world: WorldSpec, actuator: ActuatorSpec):
        super().__init__(urdf, world, actuator, threads=1)
