"""Speed of a population evaluation against the bare engine, measured in the same run.

Figures are physics steps per second (B individuals x T steps per call); the
ratio is what the harness keeps of the engine's own batch speed.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import statistics
import time

import numpy as np

from robots.model import read

from ..core.config import EvalConfig, GAConfig
from ..core.evaluate import Evaluator
from ..core.genome import n_genes

# the four engines in a few minutes; --population 50 or 100 is the long form (docs: verification, speed)
POPULATION, REPEATS = 10, 3


def _median_rate(fn, steps: int, repeats: int, progress=None, what: str = "") -> float:
    return statistics.median(_paired_rates([fn], steps, repeats, progress, [what])[0])


def _paired_rates(fns: list, steps: int, repeats: int, progress=None, what: list = ()) -> list:
    """Each of ``fns`` timed in turn, ``repeats`` rounds: a ratio of two is taken within a round,
    so that a machine whose speed drifts over minutes (other jobs, a shared host) moves both
    of a pair alike. Rates (control steps/s) per function, one per round."""
    rates = [[] for _ in fns]
    for i in range(repeats):
        for fn, out, name in zip(fns, rates, what):
            t0 = time.perf_counter()
            fn()
            out.append(steps / (time.perf_counter() - t0))
            if progress is not None:
                progress(f"{name} {i + 1}/{repeats}: {out[-1]:.0f} control steps/s")
    return rates


def bench(
    backend: str,
    population: int = POPULATION,
    repeats: int = REPEATS,
    strategy: str = "adaptive",
    threads: int | None = None,
    cfg: EvalConfig = EvalConfig(),
    sensors: str = "none",
    progress=None,
) -> dict:
    """Median steps/s of the bare engine and of the full evaluation, same model and controls.

    Bare: MuJoCo's rollout with no read-out processing; Bullet and DART their own Python
    loop of command + step + read joints; ODE its C shim reading joint angles only. The
    evaluation is timed with episodes run to the end (``ratio``, the harness's overhead)
    and ended at the fall (the default; ``termination_speedup``), on a random population
    (generation 0, where most individuals fall). With ``sensors``, the same population
    through the closed loop (random sensor weights), full episodes: ``closed_loop_ratio``
    is its speed over the open loop's, the median of the ratios of rounds in which each is
    timed once, one after the other; ``closed_loop_ratio_fastest`` the closed loop's fastest
    round over the open loop's fastest (on a host that slows one core at a time, for seconds,
    the fastest round is the one least slowed: Python's ``timeit`` takes the minimum for that
    reason). The ratio depends on the population: the policy's cost is per control step,
    shared by the episodes a worker steps side by side (docs: verification, speed).
    ``progress(text)``, when given, hears of every timed call.
    """
    say = None if progress is None else (lambda text: progress(f"{backend}: {text}"))
    rng = np.random.default_rng(0)
    coef = GAConfig().coef
    with contextlib.ExitStack() as stack:
        ev = stack.enter_context(Evaluator(backend, cfg, threads=threads))
        genes = rng.uniform(-1, 1, (population, n_genes(ev.n_joints, strategy)))
        if not hasattr(ev.sim, "bare_rollout"):
            raise NotImplementedError(f"backend {backend!r} has no bare_rollout baseline")
        nets = ev.networks(genes, strategy, coef)
        commands = ev.commands(nets)
        T = commands.shape[1]
        steps = population * T
        ended = ev.evaluate_genes(genes, strategy, coef).trajectory.ended  # warm-up (thread pool, caches)
        bare = _median_rate(lambda: ev.sim.bare_rollout(commands), steps, repeats, say, "bare engine")
        ev.early_termination = False
        timed = [lambda: ev.evaluate_genes(genes, strategy, coef)]
        if sensors != "none":
            ccfg = dataclasses.replace(cfg, controller=dataclasses.replace(cfg.controller, sensors=sensors))
            cl = stack.enter_context(Evaluator(backend, ccfg, threads=threads, early_termination=False))
            extra = rng.uniform(-1, 1, (population, cl.sensor_map.count * cl.n_joints))
            cgenes = np.concatenate([genes, extra], axis=1)
            cl.evaluate_genes(cgenes, strategy, coef)  # warm-up
            timed.append(lambda: cl.evaluate_genes(cgenes, strategy, coef))
        rates = _paired_rates(timed, steps, repeats, say, ["evaluation", f"closed loop ({sensors})"])
        full = statistics.median(rates[0])
        closed = None if len(rates) < 2 else statistics.median(rates[1])
        closed_ratio = None if len(rates) < 2 else statistics.median(c / o for o, c in zip(*rates))
        fastest = None if len(rates) < 2 else max(rates[1]) / max(rates[0])
        ev.early_termination = True
        early = _median_rate(lambda: ev.evaluate_genes(genes, strategy, coef), steps, repeats, say, "ended at fall")
        net = _median_rate(lambda: ev.commands(nets), steps, repeats, say, "network")
        version = ev.version()
    k = cfg.world.substeps  # rates below are control steps per second; physics steps are k times as many
    cores = threads or os.cpu_count() or 1
    return {
        "backend": backend,
        "engine_version": version,
        "population": population,
        "steps": T,
        "substeps": k,
        "bare_physics_steps_per_s": bare * k,
        "evaluation_physics_steps_per_s": full * k,
        "repeats": repeats,
        "bare_steps_per_s": bare,
        "evaluation_steps_per_s": full,
        "ratio": full / bare,
        "network_steps_per_s": net,
        "early_termination_steps_per_s": early,
        "termination_speedup": early / full,
        "steps_after_fall": float(1.0 - (np.asarray(ended) + 1).sum() / (population * (T + 1))),
        "populations_per_s": early / steps,
        "sensors": sensors,
        "closed_loop_steps_per_s": closed,
        "closed_loop_ratio": closed_ratio,
        "closed_loop_ratio_fastest": fastest,
        "cores": cores,
        "sim_s_per_wall_s_per_core": full * cfg.world.dt / cores,
        "physics_steps_per_s_per_core": full * k / cores,
        "physics_dt": cfg.world.physics_dt,
    }


def scaling(
    backend: str, population: int = 100, repeats: int = 3, strategy: str = "adaptive", cfg: EvalConfig = EvalConfig()
) -> dict:
    """The local executor's scaling: full-episode evaluation with 1 worker and with every core
    (threads for MuJoCo, worker processes for the others), measured back to back; efficiency
    = rate_n / (n rate_1)."""
    rng = np.random.default_rng(0)
    n = os.cpu_count() or 1
    rates = {}
    for workers in sorted({1, n}):
        with Evaluator(backend, cfg, threads=workers, early_termination=False) as ev:
            genes = rng.uniform(-1, 1, (population, n_genes(ev.n_joints, strategy)))
            ev.evaluate_genes(genes, strategy, GAConfig().coef)  # warm-up (pool start)
            rates[workers] = _median_rate(
                lambda: ev.evaluate_genes(genes, strategy, GAConfig().coef), population * cfg.physics_steps, repeats
            )
    return {
        "backend": backend,
        "workers": n,
        "steps_per_s": {str(k): v for k, v in rates.items()},
        "efficiency": rates[n] / (n * rates[1]),
    }


def ray_scaling(
    backend: str,
    address: str,
    population: int = 100,
    repeats: int = 3,
    strategy: str = "adaptive",
    cfg: EvalConfig = EvalConfig(),
) -> dict:
    """The Ray executor's scaling on the cluster at ``address``: a population evaluated as the
    executor does it in a run (episodes end at the fall) with 1 actor and with one per cluster
    CPU, back to back; evaluations per second and efficiency = rate_n / (n rate_1)."""
    from ..core.config import RunConfig
    from ..run.evolve import ensemble_args
    from ..run.executor import RayExecutor, connect

    n = max(1, int(connect(address).cluster_resources().get("CPU", 1)))
    args = ensemble_args(RunConfig(backend=backend, seed=0, eval=cfg))  # a run's nominal evaluation
    rng = np.random.default_rng(0)
    rates = {}
    for workers in sorted({1, n}):
        pool = RayExecutor(args, address, workers=workers)
        try:
            genes = rng.uniform(-1, 1, (population, n_genes(len(read(cfg.robot_path()).actuated), strategy)))
            pool.evaluate(genes, strategy, GAConfig().coef, 0)  # warm-up (actors load their engine)
            rates[workers] = _median_rate(
                lambda: pool.evaluate(genes, strategy, GAConfig().coef, 0), population, repeats
            )
        finally:
            pool.close()
    return {
        "backend": backend,
        "address": address,
        "workers": n,
        "evaluations_per_s": {str(k): v for k, v in rates.items()},
        "efficiency": rates[n] / (n * rates[1]),
    }


def peer(seconds: float = 3.0) -> dict | None:
    """Gymnasium's Walker2d-v5 stepped with random actions, the loop a user would write (one
    core, reset at termination): simulated seconds per wall second. None without Gymnasium."""
    try:
        import gymnasium as gym

        env = gym.make("Walker2d-v5")
    except Exception:  # gymnasium, or its MuJoCo extra, missing  # noqa: BLE001
        return None
    env.action_space.seed(0)
    env.reset(seed=0)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        n += 1
        if terminated or truncated:
            env.reset()
    wall = time.perf_counter() - t0
    dt, physics_dt = env.unwrapped.dt, env.unwrapped.model.opt.timestep
    env.close()
    return {
        "env": "Walker2d-v5",
        "gymnasium": gym.__version__,
        "steps": n,
        "dt": dt,
        "physics_dt": physics_dt,
        "cores": 1,
        "sim_s_per_wall_s_per_core": n * dt / wall,
        "physics_steps_per_s_per_core": n * round(dt / physics_dt) / wall,
    }


def run(
    names,
    population: int,
    repeats: int,
    store,
    threads: int | None = None,
    sensors: str = "none",
    with_scaling: bool = False,
    address: str | None = None,
    progress=None,
) -> list[dict]:
    """``bench`` on each engine (with ``with_scaling``, the 1-worker against all-cores scaling,
    and the Ray executor's on the cluster at ``address`` when given), and the Gymnasium peer
    measured in the same run; stored. ``progress(text)``: bench's."""
    rows = [bench(name, population, repeats, threads=threads, sensors=sensors, progress=progress) for name in names]
    for r in rows:
        r["scaling"] = scaling(r["backend"], population, repeats) if with_scaling else None
        r["ray_scaling"] = ray_scaling(r["backend"], address, population, repeats) if with_scaling and address else None
    walker2d = peer()
    for r in rows:
        r["peer"] = walker2d
        r["lead_over_peer"] = (
            None if walker2d is None else r["sim_s_per_wall_s_per_core"] / walker2d["sim_s_per_wall_s_per_core"]
        )
    store.save_experiment(
        "bench",
        {
            "backends": list(names),
            "population": population,
            "repeats": repeats,
            "sensors": sensors,
            "scaling": with_scaling,
            "address": address,
        },
        {"rows": rows},
    )
    return rows
