"""The episode loop, written once: the bookkeeping every engine's per-control-step path shares.

An adapter supplies how its engine starts episodes, reads a sample and advances a control
step; ``run`` does the rest, the same way on every engine: the running set, divergence (a
non-finite or absurd base position: the episode's read-outs are NaN from there), the
Termination test, Abandoned at the next control step once the batch's ``abandon`` is set,
the commands (a table's rows, or a Policy's checked output), and holding each ended
episode's last sample to the end. Episodes go in groups: the whole batch in lockstep (MuJoCo,
ODE, one native call per control step for all of them) or one at a time (Bullet and DART,
whose worlds step one at a time). The open loop of MuJoCo and ODE, a whole batch in native
code (``mujoco.rollout``, the shim's ``gb_rollout``), keeps its own loop there.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

import numpy as np

from .base import Policy, Sample, Termination, Trajectory, check_abandon
from .common import ABSURD, check_policy_commands, hold_after, is_down


class Recording:
    """The read-outs of a batch of B episodes of T control steps, samples 0..T: (B, T + 1, ...)
    arrays (``empty``: NaN until read; or views of an adapter's own read-out array); the
    adapter's ``read`` writes them at the running episodes' rows."""

    def __init__(self, pos, quat, com, q, links=None, lquat=None):
        self.pos, self.quat, self.com, self.q, self.links, self.lquat = pos, quat, com, q, links, lquat
        B, S = pos.shape[:2]
        self.diverged = np.zeros(B, dtype=bool)
        self.ended = np.full(B, S - 1)

    @classmethod
    def empty(cls, B: int, T: int, J: int, L: int, links: bool) -> Recording:
        """NaN arrays for B episodes of T control steps (links: the L link frames too)."""

        def nan(*shape):
            return np.full((B, T + 1, *shape), np.nan)

        return cls(nan(3), nan(4), nan(3), nan(J), nan(L, 3) if links else None, nan(L, 4) if links else None)

    def sample(self, rows: np.ndarray, t: int) -> Sample:
        return Sample(
            self.pos[rows, t],
            self.quat[rows, t],
            self.com[rows, t],
            self.q[rows, t],
            None if self.links is None else self.links[rows, t],
            None if self.lquat is None else self.lquat[rows, t],
        )

    def trajectory(self, dt: float, link_names: tuple) -> Trajectory:
        """The Trajectory, each ended episode's last sample held to the end."""
        hold_after([self.pos, self.quat, self.com, self.q, self.links, self.lquat], self.ended)
        return Trajectory(
            dt,
            self.pos,
            self.quat,
            self.com,
            self.q,
            self.diverged,
            ["non-finite state" if d else "" for d in self.diverged],
            link_names if self.links is not None else (),
            self.links,
            self.lquat,
            self.ended,
        )


def table_commands(commands: np.ndarray) -> Callable:
    """commands(rows, t, rec) of an open loop: the table's rows at control step t."""
    return lambda rows, t, rec: commands[rows, t]


def policy_commands(policy: Policy, joints: int) -> Callable:
    """commands(rows, t, rec) of a closed loop: the policy's commands from the rows' sample, checked."""
    return lambda rows, t, rec: check_policy_commands(policy(rows, t, rec.sample(rows, t)), len(rows), joints)


def run(
    rec: Recording,
    groups: Iterable[np.ndarray],
    start: Callable[[np.ndarray], None],
    read: Callable[[np.ndarray, int], None],
    advance: Callable[[np.ndarray, int, np.ndarray], None],
    commands: Callable,
    termination: Termination | None,
    abandon,
) -> Recording:
    """Each group of episodes (arrays of batch indices) from ``start(rows)``: per control step t,
    ``read(rows, t)`` writes the running rows' sample t into ``rec``; a diverged row stops (NaN
    from t) and a row that ``termination`` finds down ends at t; then, unless t is the last,
    ``advance(rows, t, commands(rows, t, rec))`` holds the commands for one control step."""
    T = rec.pos.shape[1] - 1
    for group in groups:
        start(group)
        active = np.asarray(group)
        for t in range(T + 1):
            read(active, t)
            pos = rec.pos[active, t]
            bad = ~(np.all(np.isfinite(pos), axis=1) & (np.abs(pos).max(axis=1) < ABSURD))
            for b in active[bad]:
                rec.diverged[b] = True
                rec.pos[b, t:] = rec.quat[b, t:] = rec.com[b, t:] = rec.q[b, t:] = np.nan
            active = active[~bad]
            if termination is not None and len(active):
                down = is_down(rec.com[active, t, 2], rec.com[active, 0, 2], rec.quat[active, t], termination)
                rec.ended[active[down]] = t
                active = active[~down]
            if t == T or not len(active):
                break
            check_abandon(abandon)
            advance(active, t, commands(active, t, rec))
    return rec
