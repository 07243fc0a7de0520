"""The closed-loop path of every engine: a policy that replays fixed commands is exactly rollout."""

import numpy as np
import pytest

from backends.base import ActuatorSpec, Termination, WorldSpec
from robots.biped import urdf_path

from conftest import require


class Replay:
    """The Policy protocol over a fixed (B, T, J) command table; records what it was shown."""

    def __init__(self, commands, rows=None):
        self.commands = commands
        self.rows = np.arange(len(commands)) if rows is None else rows
        self.seen = []

    def __call__(self, indices, t, sample):
        assert sample.joint_pos.shape == (len(indices), self.commands.shape[2])
        assert sample.link_pos.shape[0] == len(indices) and sample.link_quat.shape[-1] == 4
        self.seen.append((t, sample.base_pos.copy()))
        return self.commands[self.rows[indices], t]

    def subset(self, indices):
        return Replay(self.commands, self.rows[indices])


def _commands(batch=3, steps=150, joints=6):
    t = np.arange(steps) * 0.01
    phase = np.arange(batch)[:, None, None] * 0.7 + np.arange(joints)[None, None, :] * 0.4
    return 0.4 * np.sin(2 * np.pi * 1.2 * t[None, :, None] + phase)


@pytest.mark.parametrize("name", ["mujoco", "bullet", "dart", "ode"])
@pytest.mark.parametrize("threads", [1, 2])
def test_replayed_commands_are_rollout_bit_for_bit(name, threads):
    require(name)
    import backends

    sim = backends.get(name).load(urdf_path("planar"), WorldSpec(), ActuatorSpec(), threads=threads)
    try:
        cmd = _commands()
        stop = Termination(0.7, 1.0)
        a = sim.rollout(cmd, record_links=True, termination=stop)
        policy = Replay(cmd)
        b = sim.closed_loop(policy, len(cmd), cmd.shape[1], termination=stop)
        for field in ("base_pos", "base_quat", "com", "joint_pos", "link_pos", "link_quat", "ended", "diverged"):
            np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
        if threads == 1:  # the policy saw each step's own sample (in the parent process)
            t0 = [s for t, s in policy.seen if t == 0][0]
            np.testing.assert_array_equal(t0[0], a.base_pos[0, 0])
    finally:
        sim.close()


@pytest.mark.parametrize("name", ["mujoco", "bullet", "dart", "ode"])
@pytest.mark.parametrize("threads", [1, 2])
def test_replayed_commands_with_pushes_and_poses_are_rollout_bit_for_bit(name, threads):
    """The pushes and posed starts of the robustness study reach the closed loop as they reach
    rollout: episode 0 pushed forward, 1 posed, 2 both (against a push backward)."""
    require(name)
    import backends

    sim = backends.get(name).load(urdf_path("planar"), WorldSpec(), ActuatorSpec(), threads=threads)
    try:
        cmd = _commands()
        B, T, J = cmd.shape
        forces = np.zeros((B, T, 3))
        forces[0, 40:50, 0], forces[2, 60:70, 0] = 150.0, -100.0
        rng = np.random.default_rng(11)
        initial = np.clip(rng.normal(0.0, 0.05, (B, J)), -0.3, 0.3)
        initial[0] = 0.0
        stop = Termination(0.7, 1.0)
        a = sim.rollout(cmd, record_links=True, termination=stop, forces=forces, initial=initial)
        b = sim.closed_loop(Replay(cmd), B, T, termination=stop, forces=forces, initial=initial)
        plain = sim.rollout(cmd, record_links=True, termination=stop)
        for field in ("base_pos", "base_quat", "com", "joint_pos", "link_pos", "link_quat", "ended", "diverged"):
            np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
        assert not np.array_equal(a.base_pos[0], plain.base_pos[0])  # the push moved episode 0
        np.testing.assert_allclose(b.joint_pos[1, 0], initial[1], atol=1e-6)  # episode 1 starts at its pose
    finally:
        sim.close()


class _Broken(Replay):
    """A policy whose commands go non-finite at control step 3."""

    def __call__(self, indices, t, sample):
        out = super().__call__(indices, t, sample)
        return out * np.nan if t == 3 else out


@pytest.mark.parametrize("name", ["mujoco", "bullet", "dart", "ode"])
def test_a_policy_giving_bad_commands_gets_the_same_message_on_every_engine(name):
    require(name)
    import backends

    sim = backends.get(name).load(urdf_path("planar"), WorldSpec(), ActuatorSpec(), threads=1)
    try:
        with pytest.raises(ValueError, match=r"policy gave commands of shape \(\d+, 6\) \(finite values of shape"):
            sim.closed_loop(_Broken(_commands(batch=1)), 1, 20)
    finally:
        sim.close()


def test_mujocos_open_loop_stays_on_its_native_threads():
    """At two threads MuJoCo's open loop is one rollout call on native threads, started in no
    worker process; its closed loop, whose policy runs in Python, goes to worker processes."""
    import multiprocessing

    import backends

    require("mujoco")
    sim = backends.get("mujoco").load(urdf_path("planar"), WorldSpec(), ActuatorSpec(), threads=2)
    try:
        cmd = _commands(batch=4, steps=40)
        before = len(multiprocessing.active_children())
        sim.rollout(cmd)
        assert len(multiprocessing.active_children()) == before
        sim.closed_loop(Replay(cmd), len(cmd), cmd.shape[1])
        assert len(multiprocessing.active_children()) == before + 2
    finally:
        sim.close()
