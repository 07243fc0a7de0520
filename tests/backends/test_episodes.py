"""The episode loop's bookkeeping (backends.episodes.run), on a constructed read-out with known
answers: which episodes run, where they end or diverge, what is held, what the policy sees.
Every engine's own paths through it: test_termination.py, test_divergence.py, test_abandon.py."""

import threading

import numpy as np
import pytest

from backends.base import Abandoned, Termination
from backends.episodes import Recording, policy_commands, run, table_commands

B, T, J = 3, 10, 2
RATE = np.array([0.0, 0.08, 0.01])  # centre of mass sinks RATE per control step; episode 1 is down at t = 4
DIVERGES_AT = {2: 6}  # episode 2's base position is infinite from t = 6
TERM = Termination(com_fraction=0.7, max_tilt=1.0)


def _engine(rec, calls):
    def read(rows, t):
        for b in rows:
            rec.pos[b, t] = [0.1 * t, 0.0, np.inf if t >= DIVERGES_AT.get(b, T + 1) else 1.0]
            rec.quat[b, t] = [1.0, 0.0, 0.0, 0.0]
            rec.com[b, t] = [0.1 * t, 0.0, 1.0 - RATE[b] * t]
            rec.q[b, t] = [t, -t]

    def advance(rows, t, cmd):
        calls.append((tuple(rows), t, cmd.copy()))

    return read, advance


@pytest.mark.parametrize("lockstep", [True, False])
def test_ends_divergence_and_the_held_samples(lockstep):
    rec, calls, started = Recording.empty(B, T, J, 0, False), [], []
    read, advance = _engine(rec, calls)
    groups = [np.arange(B)] if lockstep else [np.array([b]) for b in range(B)]
    table = np.arange(B * T * J, dtype=float).reshape(B, T, J)
    run(rec, groups, started.append, read, advance, table_commands(table), TERM, threading.Event())
    assert len(started) == len(groups)
    assert rec.ended.tolist() == [T, 4, T] and rec.diverged.tolist() == [False, False, True]
    assert np.isnan(rec.com[1, 5:]).all()  # not read after the end ...
    traj = rec.trajectory(0.01, ())
    np.testing.assert_array_equal(traj.com[1, 5:], np.repeat(traj.com[1, 4:5], T - 4, axis=0))  # ... then held
    assert np.isnan(rec.pos[2, 6:]).all() and np.isnan(rec.q[2, 6:]).all() and np.isfinite(rec.q[2, :6]).all()
    stepped = {b: [t for rows, t, _ in calls if b in rows] for b in range(B)}
    assert stepped == {0: list(range(T)), 1: list(range(4)), 2: list(range(6))}  # never past an end
    for rows, t, cmd in calls:
        np.testing.assert_array_equal(cmd, table[list(rows), t])
    assert traj.reasons == ["", "", "non-finite state"] and traj.ended.tolist() == [T, 4, T]


def test_a_policy_sees_the_running_rows_and_is_checked():
    rec, calls, seen = Recording.empty(B, T, J, 0, False), [], []
    read, advance = _engine(rec, calls)

    def policy(rows, t, sample):
        seen.append((rows.tolist(), t, sample.joint_pos.copy()))
        return np.zeros((len(rows), J))

    run(rec, [np.arange(B)], lambda rows: None, read, advance, policy_commands(policy, J), TERM, threading.Event())
    assert seen[5][:2] == ([0, 2], 5) and seen[6][:2] == ([0], 6)
    np.testing.assert_array_equal(seen[5][2], [[5, -5], [5, -5]])
    rec = Recording.empty(B, T, J, 0, False)
    read, advance = _engine(rec, calls)
    bad = policy_commands(lambda rows, t, s: np.zeros((len(rows), 1)), J)
    with pytest.raises(ValueError, match=r"policy gave commands of shape \(3, 1\)"):
        run(rec, [np.arange(B)], lambda r: None, read, advance, bad, None, threading.Event())


def test_abandoned_at_the_next_control_step():
    rec, calls = Recording.empty(B, T, J, 0, False), []
    read, advance = _engine(rec, calls)
    flag = threading.Event()

    def stop_after_two(rows, t, cmd):
        advance(rows, t, cmd)
        if t == 1:
            flag.set()

    with pytest.raises(Abandoned):
        run(rec, [np.arange(B)], lambda r: None, read, stop_after_two, table_commands(np.zeros((B, T, J))), None, flag)
    assert [t for _, t, _ in calls] == [0, 1]
