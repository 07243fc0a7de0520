"""What the commands share: the error policy, output, option sets, and argument checks."""

from __future__ import annotations

import dataclasses
import functools
import json
import os
import sys
from pathlib import Path

import click

import backends
from backends.base import ACTUATOR_MODELS, BackendError
from robots.model import UrdfError
from robots.model import read as read_robot

from ..core import genome as genome_mod
from ..core import profiles
from ..core.config import FITNESS_VERSION, FITNESS_VERSIONS, OPTIMIZERS, ConfigError, EvalConfig, GAConfig
from ..core.genome import GenomeError
from ..core.sensors import SENSOR_SETS
from ..core.settings import from_dict, override, parse_setting
from ..core.walker import WALKER_RULE_VERSION, WALKER_RULES
from ..run.store import DEFAULT_DB, StoreError
from .signals import ignore, interrupted

USER_ERRORS = (BackendError, ConfigError, GenomeError, StoreError, UrdfError)


class _FiniteUnit(click.FloatRange):
    """A number in [0, 1] (click's FloatRange lets NaN through: every comparison with it is false)."""

    def convert(self, value, param, ctx):
        v = super().convert(value, param, ctx)
        if v != v:
            self.fail(f"{value!r} is not a number in [0, 1]", param, ctx)
        return v


FINITE_UNIT = _FiniteUnit(0.0, 1.0)


def fail(message: str) -> None:
    """The one line of every user-facing error (an engine's multi-line message folded), exit 2."""
    if interrupted():
        ignore()  # a clean-up may have put a handler back: the exit is not interrupted again
    click.echo(f"gaitbench: error: {' '.join(str(message).split())}", err=True)
    sys.exit(2)


def emit(obj, as_json: bool, text: str) -> None:
    click.echo(json.dumps(obj, indent=2, default=jsonable) if as_json else text)


def jsonable(x):
    if hasattr(x, "tolist"):
        return x.tolist()
    if dataclasses.is_dataclass(x):
        return dataclasses.asdict(x)
    raise TypeError(f"not serialisable: {type(x).__name__}")


VERSIONED = ("fitness_version", "walker_rule")  # what a genome file of an earlier release may record otherwise


def load_genome(path: Path, settings=()):
    """A genome file and the evaluation configuration stored in it (the defaults if none).
    ``settings`` (``--set`` items) naming ``fitness_version`` or ``walker_rule`` apply before the
    recorded configuration is checked, so that a file of an earlier release can be walked under
    this one's fitness; one message saying what to pass when it records a fitness this release
    does not compute."""
    g = genome_mod.load(path)
    evaluation = dict(g.evaluation)
    for item in settings:
        key, value = parse_setting(item)
        if key in VERSIONED and evaluation:
            evaluation[key] = value
    recorded = evaluation.get("fitness_version", FITNESS_VERSION)
    if recorded not in FITNESS_VERSIONS:
        raise GenomeError(
            f"{path}: evaluation.fitness_version {recorded!r}: written by an earlier gaitbench, whose fitness "
            f"this release does not compute (it computes {' or '.join(map(str, FITNESS_VERSIONS))}; CHANGELOG.md "
            f"says what changed); walk it under version {FITNESS_VERSION} with eval --set "
            f"fitness_version={FITNESS_VERSION} (its fitness will differ from the recorded one), or with "
            "the release that wrote it"
        )
    rule = evaluation.get("walker_rule", WALKER_RULE_VERSION)
    if rule not in WALKER_RULES:
        raise GenomeError(
            f"{path}: evaluation.walker_rule {rule!r}: written by an earlier gaitbench; this release applies "
            f"walker rule {' or '.join(map(str, WALKER_RULES))}: pass --set walker_rule={WALKER_RULE_VERSION}"
        )
    try:
        return g, (from_dict(EvalConfig, evaluation, "evaluation") if evaluation else EvalConfig())
    except (ConfigError, BackendError, TypeError) as exc:
        raise GenomeError(f"{path}: evaluation: {exc}") from None


def check_backend(name: str, allow_all: bool = False, option: str = "--backend") -> list:
    """The engines a value of ``option`` names ('all' = every known engine, where allowed)."""
    if allow_all and name == "all":
        return list(backends.known())
    if name not in backends.known():
        extra = " (or all)" if allow_all else ""
        raise BackendError(f"{option}: unknown backend {name!r}; known: {', '.join(backends.known())}{extra}")
    return [name]


def check_engine_list(text: str, option: str = "--backend") -> list:
    """An engine list (evolve's --backend, --select-on): one engine, several joined by ','
    (each once), or all."""
    if text == "all":
        return list(backends.known())
    names = [n.strip() for n in text.split(",")]
    for n in names:
        check_backend(n, option=option)
    if len(set(names)) != len(names):
        raise BackendError(f"{option} {text!r} names an engine twice")
    return names


def db_option(help_text: str | None = "The result is stored here (for reports).", **kw):
    return click.option(
        "--db",
        type=click.Path(dir_okay=False, path_type=Path),
        default=DEFAULT_DB,
        show_default=True,
        help=help_text,
        **kw,
    )


def out_option(help_text: str | None = None):
    return click.option(
        "--out",
        type=click.Path(file_okay=False, path_type=Path),
        default=Path("results"),
        show_default=True,
        help=help_text,
    )


def profile_option(help: str):
    """--profile NAME (harness.core.profiles), default fair."""
    return click.option(
        "--profile", type=click.Choice(list(profiles.PROFILES)), default="fair", show_default=True, help=help
    )


def eval_options(f):
    """--robot, --world, --actuator, --slope, --set and --profile (its settings go before --set's:
    the command sees them as the first --set items)."""

    command = f

    @functools.wraps(command)
    def profiled(*args, profile="fair", settings=(), **kwargs):
        return command(*args, settings=profiles.settings(profile) + tuple(settings), **kwargs)

    f = profile_option(
        "fair: the engines compared on equal terms; paper: the paper's own setting, not equal "
        "across engines (docs: reference, model)."
    )(profiled)
    f = click.option(
        "--robot",
        type=click.Path(dir_okay=False, path_type=Path),
        default=None,
        help="Any URDF that passes check-urdf (default: the paper's biped).",
    )(f)
    f = click.option(
        "--world",
        type=click.Choice(["planar", "3d"]),
        default=None,
        help="Sagittal-plane (planar) or floating-base (3d) robot.",
    )(f)
    f = click.option(
        "--actuator",
        type=click.Choice(list(ACTUATOR_MODELS)),
        default=None,
        help="Joint actuator model: spring, velocity (one law on every engine) or motor (each engine's own "
        "velocity motor; docs: reference, model).",
    )(f)
    f = click.option("--slope", type=float, default=None, help="Ground slope in degrees, uphill along +x.")(f)
    f = click.option(
        "--set",
        "settings",
        multiple=True,
        metavar="SECTION.FIELD=VALUE",
        help="Any evaluation setting, repeatable: fitness.alternation_power=3, "
        "controller.spring_band=0.8, world.friction=0.8 (docs: reference, settings).",
    )(f)
    return f


def executor_options(what: str):
    """--executor and --address; ``what`` says what runs where."""

    def deco(f):
        @functools.wraps(f)
        def checked(*args, **kwargs):  # an unreachable cluster fails in seconds, before anything is created
            if kwargs.get("executor") == "ray":
                from ..run.executor import check_reachable

                check_reachable(kwargs["address"])
            return f(*args, **kwargs)

        g = click.option(
            "--executor",
            type=click.Choice(["local", "ray"]),
            default="local",
            show_default=True,
            help=f"Where {what}: here, or on a Ray cluster (pip install -e '.[cluster]'; same results).",
        )(checked)
        return click.option(
            "--address",
            default="auto",
            show_default=True,
            help="The Ray cluster (HOST:PORT, or auto: the one this machine runs).",
        )(g)

    return deco


def allow_code_change_option(f):
    return click.option(
        "--allow-code-change",
        is_flag=True,
        help="Resume an interrupted run although the harness's code (the sha256 of its source files) differs "
        "from the run's "
        "(engine and robot must match).",
    )(f)


def optimizer_options(f):
    """--optimizer and --population (its default depends on the optimiser: presets.population)."""
    f = click.option(
        "--population",
        type=click.IntRange(2, 100000),
        default=None,
        help=f"Individuals per generation [ga: {GAConfig.population}; cma: 4 + 3 ln N for N genes, pycma's].",
    )(f)
    return click.option(
        "--optimizer",
        type=click.Choice(OPTIMIZERS),
        default=GAConfig.optimizer,
        show_default=True,
        help="The paper's GA, or CMA-ES (pycma; sep-cma: a diagonal covariance) over the same genes.",
    )(f)


def campaign_options(f):
    """What every multi-run experiment takes: --generations, --stage-generations, --optimizer,
    --population, --db, --out, --executor, --address, --allow-code-change and --json."""
    for option in reversed(
        [
            click.option(
                "--generations", type=click.IntRange(1, 100000), default=GAConfig.generations, show_default=True
            ),
            click.option(
                "--stage-generations",
                type=click.IntRange(1, 100000),
                default=None,
                help="Generations of a curriculum's later stages (default: --generations).",
            ),
            optimizer_options,
            db_option(None),
            out_option(),
            executor_options("the runs go (ray: every run a task)"),
            allow_code_change_option,
            click.option("--json", "as_json", is_flag=True),
        ]
    ):
        f = option(f)
    return f


def sensors_option(f=None, *, default="none"):
    """--sensors; ``default`` None leaves it to the caller (evolve's --preset)."""
    option = click.option(
        "--sensors",
        type=click.Choice(list(SENSOR_SETS)),
        default=default,
        show_default=default is not None,
        help="Closed loop: proprioception (and contact, and the centre of mass) into the network (none: open loop)"
        + (" [preset]." if default is None else "."),
    )
    return option(f) if f is not None else option


def eval_config(base: EvalConfig, robot, world, actuator, slope, settings=()) -> EvalConfig:
    """``base`` with the evaluation options applied (``settings``: --set, after the others)."""
    w = base.world
    w = dataclasses.replace(w, world=world or w.world, slope_deg=w.slope_deg if slope is None else slope)
    a = base.actuator if actuator is None else dataclasses.replace(base.actuator, model=actuator)
    r = base.robot if robot is None else str(robot)
    cfg = override(dataclasses.replace(base, robot=r, world=w, actuator=a), settings)
    if cfg.actuator.model == "velocity":
        note_unstable_velocity_law(cfg)
    return cfg


def note_unstable_velocity_law(cfg: EvalConfig) -> None:
    """A note on stderr when the explicit velocity law is unstable at the physics step (it would
    chatter between its torque caps on every engine): what to raise, or the engines' own motors."""
    from backends.common import SERVO_STABILITY, servo_stability
    from robots.rigid import rigid_model

    robot = read_robot(cfg.robot_path())
    index = float(servo_stability(rigid_model(robot), robot.actuated, cfg.actuator, cfg.world).max(initial=0.0))
    if index >= SERVO_STABILITY:
        tv = cfg.actuator.velocity_time_constant
        click.echo(
            f"note: the velocity law's stability index is {index:.3g} at the {cfg.world.physics_dt * 1e3:g} ms "
            f"physics step (stable below {SERVO_STABILITY:g}): it will chatter between its torque caps; raise "
            f"actuator.velocity_time_constant to more than {tv * index / SERVO_STABILITY:.3g} s, "
            "or use --actuator motor",
            err=True,
        )


def check_writable_dir(path: Path, option: str = "--out") -> None:
    """The folder exists (or can be made) and takes files: checked before any work starts."""
    try:
        Path(path).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise StoreError(f"{option} {path}: cannot create it ({exc.strerror or exc})") from None
    if not os.access(path, os.W_OK):
        raise StoreError(f"{option} {path}: not writable")


def with_sensors(cfg: EvalConfig, sensors: str) -> EvalConfig:
    return dataclasses.replace(cfg, controller=dataclasses.replace(cfg.controller, sensors=sensors))
