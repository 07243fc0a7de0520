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

from typing import NamedTuple


class Preset(NamedTuple):
    sensors: str
    randomize: str
    conditions: int
    combine: str
    select_on: str
    select_by: str
    words: str  # what --help says


PRESETS = {
    "walker": Preset("proprio+contact", "soft_start=0:0.2", 3, "min-of-means", "all", "walkers",
                     "closed loop, launch randomised over 3 draws, selected walkers first on all four engines"),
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
