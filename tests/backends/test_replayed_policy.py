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
