"""The walker census's cells: what a cell's text means, parsed to canonical stages.

A cell's "evolved on" is one engine or several joined by ',' (the fitness combined over
them; 'all' for the four), optionally with domain randomisation after '@' and evaluation
settings of its own (--set's, over the experiment's) in braces:
'mujoco,ode@friction=0.6:1.2{fitness.antiphase_target=0.75}'.
A curriculum is stages joined by '>': 'mujoco>all' evolves seed S on MuJoCo, then goes on
on the four engines from that run's next population (evolve --init-from), every seed
whatever its first stage gave; the champion judged is the last stage's, under the last
stage's settings ('mujoco>mujoco{fitness.antiphase_target=0.75}': a curriculum in the fitness).
``conditions`` (evolve --conditions) applies to every randomised stage: K draws per generation,
combined by ``combine`` with the engines (a stage without '@' has only the nominal condition).
A last stage may end in '~ENGINES': its champion is chosen by a walk on those engines
('mujoco~all': evolved on MuJoCo, selected on the four, so the four no longer test transfer).
The evolution is the stage's without the '~' (the same runs, found in the store and reused:
selection changes which individual is judged, not what evolved); each run's champion is then
selected as ``gaitbench select`` does (OUT/run-N/champion-on-ENGINES[-walkers].json).
"""

from __future__ import annotations

import json
from typing import NamedTuple

import backends

from ..core.config import ConfigError, EvalConfig
from ..core.ensemble import parse_randomize, randomize_text
from ..core.settings import override, parse_setting


class Stage(NamedTuple):
    """One stage of a cell, in canonical form: engines 'a,b', randomisation 'k=lo:hi,...'
    ('' none), settings 'section.field=JSON;...' sorted by field ('' none), the engines its
    champion is selected on ('' its own fitness)."""

    engines: str
    randomize: str = ""
    settings: str = ""
    select: str = ""

    def eval_config(self, ev: EvalConfig) -> EvalConfig:
        """``ev`` with this stage's own settings applied."""
        return override(ev, self.settings.split(";"), option="--cell") if self.settings else ev


def _settings_text(inner: str, text: str) -> str:
    """'b.y=2; a.x=0.5' -> 'a.x=0.5;b.y=2' (values as JSON), each checked as --set checks it."""
    option, items = f"--cell {text!r}", {}
    for item in filter(None, (i.strip() for i in inner.split(";"))):
        key, value = parse_setting(item, option)
        if key in items:
            raise ConfigError(f"{option}: {key} set twice; each field once")
        items[key] = json.dumps(value.strip() if isinstance(value, str) else value)
    canonical = ";".join(f"{k}={items[k]}" for k in sorted(items))
    if canonical:
        override(EvalConfig(), canonical.split(";"), option=option)
    return canonical


def _engines(names: str, text: str) -> str:
    names = [n.strip() for n in names.split(",")]
    if names == ["all"]:
        names = list(backends.known())
    unknown = [n for n in names if n not in backends.known()]
    if unknown or len(set(names)) != len(names):
        raise ConfigError(
            f"--cell {text!r}: expected ENGINE[,ENGINE...][@RANDOMIZE][{{SETTINGS}}][~ENGINES] with "
            f"engines among {', '.join(backends.known())}, each once"
        )
    return ",".join(names)


def parse_cell(text: str) -> Stage:
    """'mujoco, ode@friction=0.6:1.2{fitness.antiphase_target=0.75}~all' -> Stage('mujoco,ode',
    'friction=0.6:1.2', 'fitness.antiphase_target=0.75', 'mujoco,bullet,dart,ode') (canonical forms)."""
    cut = text.rfind("~")
    select = ""
    if cut > text.rfind("}"):
        text, select = text[:cut], _engines(text[cut + 1 :], text)
    body, brace, inner = text.partition("{")
    if brace and not inner.rstrip().endswith("}"):
        raise ConfigError(f"--cell {text!r}: settings go in braces at the stage's end, {{SECTION.FIELD=VALUE;...}}")
    engines, _, randomize = body.strip().partition("@")
    return Stage(
        _engines(engines, text),
        randomize_text(parse_randomize(randomize)),
        _settings_text(inner.rstrip()[:-1], text) if brace else "",
        select,
    )


def cell_name(stage: Stage) -> str:
    return (
        stage.engines
        + (f"@{stage.randomize}" if stage.randomize else "")
        + (f"{{{stage.settings}}}" if stage.settings else "")
        + (f"~{stage.select}" if stage.select else "")
    )


def parse_stages(text: str) -> list[Stage]:
    """'mujoco>all' -> [Stage('mujoco'), Stage('mujoco,bullet,dart,ode')]: a curriculum's stages."""
    stages = [parse_cell(stage) for stage in text.split(">")]
    if any(s.select for s in stages[:-1]):
        raise ConfigError(f"--cell {text!r}: '~ENGINES' selects the champion judged, the last stage's: only there")
    return stages


def cell_name_of(stages: list[Stage]) -> str:
    return ">".join(cell_name(stage) for stage in stages)


def stages_name(text: str) -> str:
    return cell_name_of(parse_stages(text))
