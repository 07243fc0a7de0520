"""Named evolution set-ups for ``gaitbench evolve --preset``: the options a preset fills in when
they are not given (an option given on the command line always wins).

``walker`` (the default, the main job) is the walker census's best cell (docs: findings, walkers;
census16 selected walkers first: a version-2 walker on all four engines in 3 of 10 seeds,
Wilson 11-60 %): the closed loop (joint angles, rates and foot contacts into the network), the
launch randomised (commands rising from standing over 0-0.2 s, three draws per generation,
each engine's fitness their mean), and the champion chosen by a walk on the four engines,
walkers first. ``open-loop`` is the paper's set-up: no sensors, the nominal launch, the best
evolved fitness is the champion; about 5x faster.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import backends

from ..core.config import EvalConfig, GAConfig, RunConfig
from ..core.ensemble import parse_randomize, randomize_text

MAIN_JOB_GENERATIONS = (
    60  # the walker census cells' budget: the main job is one of their runs (docs: findings, walkers)
)


class Preset(NamedTuple):
    sensors: str
    randomize: str
    conditions: int
    combine: str
    select_on: str
    select_by: str
    words: str  # what --help says


PRESETS = {
    "walker": Preset(
        "proprio+contact",
        "soft_start=0:0.2",
        3,
        "min-of-means",
        "all",
        "walkers",
        "closed loop, launch randomised over 3 draws, selected walkers first on all four engines",
    ),
    "open-loop": Preset("none", "", 1, "min", "", "fitness", "the paper's open loop, the best evolved fitness"),
}
DEFAULT_PRESET = "walker"


def resolve(name: str, **given) -> dict:
    """The options of ``given`` that are None filled in from preset ``name``. A preset's ranking
    needs engines to walk on: with ``select_on`` given as '' it falls back to the fitness."""
    preset = PRESETS[name]._asdict()
    unknown = sorted(set(given) - set(preset))
    if unknown:
        raise KeyError(f"not preset options: {', '.join(unknown)}")
    out = {k: preset[k] if v is None else v for k, v in given.items()}
    if "select_by" in out and given.get("select_by") is None and not out.get("select_on"):
        out["select_by"] = "fitness"
    return out


def run_config(
    preset: str = DEFAULT_PRESET,
    *,
    backend: str = RunConfig.backend,
    seed: int = RunConfig.seed,
    generations: int = MAIN_JOB_GENERATIONS,
    eval: EvalConfig | None = None,
    init_from: str = "",
    sensors: str | None = None,
    randomize: str | None = None,
    conditions: int | None = None,
    combine: str | None = None,
    select_on: str | None = None,
    select_by: str | None = None,
    **ga,
) -> RunConfig:
    """The RunConfig ``gaitbench evolve`` runs: its options (None: the preset's), the GA's
    fields (``ga``) over GAConfig's defaults, ``generations`` the main job's. The one place
    the command's defaults are made: ``run_config()`` is the main job (``main_job``)."""
    o = resolve(
        preset,
        sensors=sensors,
        randomize=randomize,
        conditions=conditions,
        combine=combine,
        select_on=select_on,
        select_by=select_by,
    )
    if o["select_on"] == "all":
        o["select_on"] = ",".join(backends.known())
    ev = eval if eval is not None else EvalConfig()
    ev = dataclasses.replace(ev, controller=dataclasses.replace(ev.controller, sensors=o["sensors"]))
    return RunConfig(
        backend=backend,
        seed=seed,
        ga=GAConfig(generations=generations, **ga),
        combine=o["combine"],
        randomize=randomize_text(parse_randomize(o["randomize"])),
        conditions=o["conditions"],
        init_from=init_from,
        select_on=o["select_on"],
        select_by=o["select_by"],
        eval=ev,
    )


def population(optimizer: str, given: int | None) -> int:
    """The population a command runs when --population is not given: the GA's 100, or 0 for
    CMA-ES (pycma's default from the number of genes, harness.core.cmaes.default_population)."""
    if given is not None:
        return given
    return GAConfig.population if optimizer == "ga" else 0


def main_job() -> RunConfig:
    """What ``gaitbench evolve`` runs with no options (and ``make evolve``)."""
    return run_config()
