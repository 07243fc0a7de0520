"""Batch rollout for engines whose API steps one world at a time (Bullet, DART).

The subclass provides ``_start_episode()``, ``_joint_state()`` (angles and rates of the
actuated joints), ``_torque(tau)`` (joint torques for the next physics step), ``_push(f)`` (a
world-frame force on the base's centre of mass for the next physics step), ``_advance()``
(one physics step), ``_read()`` (base position, base quaternion w-x-y-z, centre of mass)
and ``_link_frames()`` (origins (L, 3) and quaternions (L, 4) of the link frames of
``robot.subtree``); its constructor calls ``_load()`` first. The torque law at every physics
step lives here; the episode loop (open loop from a command table, closed loop from a
Policy) is ``backends.episodes``, one world at a time.
"""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np

from .base import ActuatorSpec, Policy, Termination, Trajectory, WorldSpec
from .common import check_commands, check_forces, check_initial, joint_torque, load_robot, velocity_gains
from .episodes import Recording, policy_commands, table_commands
from .episodes import run as run_episodes

# A closed loop's episodes stepped side by side, each in a world of its own (this one and clones
# made once): the policy is asked once per control step for all of them, and its cost is per
# call (the contact sensor's foot geometry, the network step), not per episode.
LOCKSTEP = 16


class SteppedRollout:
    joint_names: tuple
    dt: float

    def _load(self, urdf: Path, world: WorldSpec, actuator: ActuatorSpec) -> None:
        """What every stepped adapter keeps: the robot, its rigid model, the world and the
        actuator, and the torque law's per-joint caps and gains."""
        self.robot, self.rigid = load_robot(urdf, world)
        self.urdf, self.world_spec, self.actuator, self.dt = urdf, world, actuator, world.dt
        self.joint_names = self.robot.actuated
        self.effort = np.array([e for _, _, e, _ in self.robot.limits])
        self.kv = velocity_gains(actuator, self.rigid, self.joint_names, world)
        self.substeps = world.substeps
        self.abandon = threading.Event()  # set from another thread: the batch in progress stops (episodes)
        self._clones = []  # the other worlds of a lockstep group (LOCKSTEP)

    def _world(self, i: int):
        """The i-th world of a lockstep group: this one, then clones of it (same robot and settings)."""
        while len(self._clones) < i:
            self._clones.append(type(self)(self.urdf, self.world_spec, self.actuator))
        return self if i == 0 else self._clones[i - 1]

    def close(self) -> None:
        for w in [self, *self._clones]:
            w._close()
        self._clones = []

    def _control_step(self, command: np.ndarray, force: np.ndarray | None = None) -> None:
        """Hold ``command`` (and ``force`` on the base, ``_push``) for one control step: the
        torque law at each physics step, or the engine's own velocity motor given the target
        rates (``_motor``; model 'motor')."""
        motor = self.actuator.model == "motor"
        for _ in range(self.substeps):
            if motor:
                self._motor(command)
            else:
                q, qd = self._joint_state()
                self._torque(joint_torque(self.actuator, command, q, qd, self.effort, self.kv))
            if force is not None:
                self._push(force)
            self._advance()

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
        return self._episodes(
            B,
            T,
            record_links,
            termination,
            table_commands(cmd),
            check_forces(forces, B, T),
            check_initial(initial, B, J),
            1,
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
        J = len(self.joint_names)
        return self._episodes(
            batch,
            steps,
            True,
            termination,
            policy_commands(policy, J),
            check_forces(forces, batch, steps),
            check_initial(initial, batch, J),
            LOCKSTEP,
        )

    def _episodes(self, B, T, record_links, termination, commands, forces, initial, group: int) -> Trajectory:
        """episodes.run in groups of ``group`` episodes stepped side by side (an open loop: one at
        a time), episode b in world b % group (``_world``): each started by ``_start_episode``,
        read by ``_joint_state``, ``_read`` (and ``_link_frames``), advanced by ``_control_step``.
        Abandoned at the next control step once ``abandon`` is set (the batch runs in this
        process and nothing else can stop it)."""
        rec = Recording.empty(B, T, len(self.joint_names), len(self.robot.subtree), record_links)

        def start(rows):
            for b in rows:
                self._world(b % group)._start_episode(None if initial is None else initial[b])

        def read(rows, t):
            for b in rows:
                w = self._world(b % group)
                rec.q[b, t] = w._joint_state()[0]
                rec.pos[b, t], rec.quat[b, t], rec.com[b, t] = w._read()
                if record_links:
                    rec.links[b, t], rec.lquat[b, t] = w._link_frames()

        def advance(rows, t, cmd):
            for k, b in enumerate(rows):
                push = None if forces is None or not forces[b, t].any() else forces[b, t]
                self._world(b % group)._control_step(cmd[k], push)

        groups = (np.arange(start, min(B, start + group)) for start in range(0, B, group))
        run_episodes(rec, groups, start, read, advance, commands, termination, self.abandon)
        return rec.trajectory(self.dt, self.robot.subtree)

    def bare_rollout(self, commands: np.ndarray) -> None:
        """The engine's own loop: the torque law, step, read joints, nothing else (speed baseline)."""
        B, T, _ = commands.shape
        for b in range(B):
            self._start_episode()
            for t in range(T):
                self._control_step(commands[b, t])
