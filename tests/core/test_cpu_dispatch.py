"""Results do not depend on which SIMD kernels numpy dispatches to on this CPU.

numpy picks float64 kernels by CPU feature at import: its arcsin and arccos give other last bits on
an AVX-512 CPU than on an AVX2 one, and evolution grows last bits into other runs. The sensors and
the tilt use the C library's asin/acos instead. Each check runs in fresh interpreters, one per dispatch
level this CPU has (``NPY_DISABLE_CPU_FEATURES`` turns the higher ones off), and asserts bit-equal
results. On a CPU without AVX-512 the episode check compares AVX2 with itself; the sensor check still
compares AVX2 with numpy's baseline kernels.
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

# numpy's table of the CPU features it found and dispatches on (a private module: the one place it is kept)
from numpy._core._multiarray_umath import __cpu_features__ as CPU_FEATURES

from backends.common import arccos, arcsin

ABOVE_AVX2 = ("X86_V4", "AVX512_ICL", "AVX512_SPR", "AVX512F", "AVX512_SKX")


def _run(code: str, disable: tuple[str, ...]) -> dict:
    env = dict(os.environ)
    present = [f for f in disable if CPU_FEATURES.get(f)]
    env.pop("NPY_DISABLE_CPU_FEATURES", None)
    if present:
        env["NPY_DISABLE_CPU_FEATURES"] = " ".join(present)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


SENSORS = """
import json, numpy as np
from harness.core.fitness import tilt
from harness.core.sensors import pitch_of
q = np.random.default_rng(1).normal(size=(20000, 4)); q /= np.linalg.norm(q, axis=1, keepdims=True)
x = np.linspace(-3, 3, 20000)
print(json.dumps({"pitch": pitch_of(q).tobytes().hex(), "tilt": tilt(q).tobytes().hex(),
                  "tanh": np.tanh(x).tobytes().hex()}))
"""


def test_the_pitch_sensor_and_the_tilt_are_the_same_at_every_dispatch_level():
    levels = [(), ABOVE_AVX2, ABOVE_AVX2 + ("X86_V3", "AVX2", "FMA3")]
    results = [_run(SENSORS, level) for level in levels]
    for key in ("pitch", "tilt"):
        assert all(r[key] == results[0][key] for r in results[1:]), key
    if CPU_FEATURES.get("X86_V3"):  # the switch takes effect: numpy's own tanh has other last bits at baseline
        assert results[-1]["tanh"] != results[0]["tanh"]


EPISODE = """
import dataclasses, json, numpy as np
from harness.core.config import EvalConfig
from harness.core.evaluate import Evaluator
cfg = EvalConfig()
cfg = dataclasses.replace(cfg, controller=dataclasses.replace(cfg.controller, sensors="proprio+contact"),
                          duration=2.0)
with Evaluator("mujoco", cfg) as ev:
    genes = np.random.default_rng(7).uniform(-1, 1, (3, 42 + ev.sensor_map.count * 6))
    r = ev.evaluate_genes(genes, "center-crossing", 0.0)
print(json.dumps({"fitness": r.scores.fitness.tobytes().hex(),
                  "joints": np.ascontiguousarray(r.trajectory.joint_pos).tobytes().hex()}))
"""


def test_a_closed_loop_episode_is_bit_identical_with_and_without_avx512():
    """numpy's tanh differs between its baseline and AVX2 kernels (not changed: it would change every
    stored result), so this check stops at AVX2."""
    assert _run(EPISODE, ()) == _run(EPISODE, ABOVE_AVX2)


def test_libm_arcsin_and_arccos_agree_with_numpy_to_an_ulp():
    x = np.random.default_rng(2).uniform(-1, 1, 10000)
    np.testing.assert_array_max_ulp(arcsin(x), np.arcsin(x), maxulp=1)
    np.testing.assert_array_max_ulp(arccos(x), np.arccos(x), maxulp=1)
    assert arcsin(np.array([[0.5]])).shape == (1, 1) and arcsin(np.array([[0.5]])).dtype == np.float64
    with pytest.raises(ValueError):
        arcsin(np.array([1.5]))  # math.asin refuses outside [-1, 1]; callers clip first
