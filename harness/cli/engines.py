"""Commands about the engines and the robot: backends, check-urdf, conformance, bench."""

from __future__ import annotations

import sys
from pathlib import Path

import click
import numpy as np

import backends
from backends.base import ActuatorSpec, WorldSpec
from backends.common import SERVO_STABILITY, servo_stability
from robots import model as robot_model
from robots.rigid import rigid_model

from ..core import profiles
from ..core.config import GAConfig
from ..run.store import Store
from ..studies import accuracy, bench, conformance, parting
from .common import check_backend, check_engine_list, db_option, emit, load_genome, profile_option, sensors_option
from .group import main


@main.command("backends")
@click.option("--json", "as_json", is_flag=True, help="Print a JSON list.")
def backends_cmd(as_json):
    """List each engine, whether it is available here, and its version."""
    rows = backends.available()
    lines = [
        f"{r['name']:<8} {'yes' if r['available'] else 'no ':<4} {r['version'] or r.get('hint', '')}" for r in rows
    ]
    try:
        import ray

        executor = {"name": "ray", "available": True, "version": ray.__version__}
    except ImportError:
        executor = {"name": "ray", "available": False, "version": None, "hint": "pip install -e '.[cluster]'"}
    lines.append(
        f"\nexecutor ray (evolve --executor ray): {executor['version'] or 'not installed: ' + executor['hint']}"
    )
    emit(rows, as_json, "engine   ok   version\n" + "\n".join(lines))


@main.command("check-urdf")
@click.argument("urdf", type=click.Path(path_type=Path))
def check_urdf(urdf):
    """Validate a URDF: one line per problem (file, element, attribute); exit 1 if any.
    What passes loads on every engine (the engines read the file through the same reader)."""
    problems = robot_model.check(urdf)
    if problems:
        for p in problems:
            click.echo(p, err=True)
        sys.exit(1)
    robot = robot_model.read(urdf)
    click.echo(
        f"{urdf}: ok; root '{robot.root}', base '{robot.base}'; motor order (one neuron each): "
        f"{', '.join(robot.actuated)}"
    )
    actuator, world = ActuatorSpec(), WorldSpec()
    index = servo_stability(rigid_model(robot), robot.actuated, actuator, world)
    worst = int(np.argmax(index))
    if index[worst] >= SERVO_STABILITY:
        click.echo(
            f"{urdf}: note: joint '{robot.actuated[worst]}': the default spring servo (kp {actuator.kp:g}, "
            f"kd {actuator.kd:g}) gives (kd h + kp h^2 / 2) / M = {index[worst]:.3g} at the "
            f"{world.physics_dt * 1e3:g} ms physics step, over {SERVO_STABILITY:g}: it will chatter instead of "
            f"tracking on every engine; lower them (--set actuator.kd=...) or use --actuator velocity"
        )


@main.command("conformance")
@click.option("--backend", default="all", show_default=True, help="An engine, or all.")
@click.option(
    "--robot",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="A floating-base URDF (default: the paper's biped).",
)
@profile_option(
    "fair: the checks the engines must pass; paper: how far they part under the paper's setting "
    "(the step- and actuator-dependent checks at its step, the fair tolerances, exit status 0; docs: verification)."
)
@db_option()
@click.option("--json", "as_json", is_flag=True)
def conformance_cmd(backend, robot, profile, db, as_json):
    """Cross-engine checks (import parity, free fall, hanging open loop, limits, standing,
    determinism); exit status 1 when any check fails."""
    engines = check_backend(backend, allow_all=True)
    if robot is not None:
        if profile != "fair":
            raise click.UsageError(
                "--robot: the profile checks (--profile other than fair) walk the paper's biped only"
            )
        robot_model.read(robot)  # a bad robot is one clear error before the store is opened
    with Store(db) as store:
        rows = conformance.run(engines, robot, store) if profile == "fair" else parting.run(engines, profile, store)
    width = max(len(r["name"]) for r in rows)
    text = "\n".join(
        f"{r['name']:<{width}}  {r['backends']:<14} {r['value']:>10.3g}  "
        + ("(measured)   " if r["limit"] != r["limit"] else f"<= {r['limit']:<8.3g} {'ok' if r['passed'] else 'FAIL'}")
        + (f"  ({r['note']})" if r.get("note") else "")
        for r in rows
    )
    if profile != "fair":
        text = f"under {profiles.WORDS[profile]}; the fair profile's tolerances: a FAIL is how far they part\n" + text
    emit({"checks": rows, "profile": profile}, as_json, text)
    if profile == "fair" and not all(r["passed"] for r in rows):
        sys.exit(1)


@main.command("bench")
@click.option("--backend", default="mujoco", show_default=True, help="An engine, several joined by ',', or all.")
@click.option("--population", type=click.IntRange(1, 100000), default=bench.POPULATION, show_default=True)
@click.option("--repeats", type=click.IntRange(1, 1000), default=bench.REPEATS, show_default=True)
@click.option(
    "--threads", type=click.IntRange(1, 1024), default=None, help="Engine worker threads (default: all cores)."
)
@sensors_option
@click.option(
    "--scaling",
    "with_scaling",
    is_flag=True,
    help="Also the local executor's scaling: 1 worker against every core (efficiency).",
)
@click.option(
    "--address",
    default=None,
    help="With --scaling: also the Ray executor's scaling on this cluster (HOST:PORT or auto), 1 actor "
    "against one per cluster CPU.",
)
@db_option()
@click.option("--json", "as_json", is_flag=True)
def bench_cmd(backend, population, repeats, threads, sensors, with_scaling, address, db, as_json):
    """Population evaluation speed as a ratio to the bare engine, measured in the same run."""
    names = check_engine_list(backend)
    with Store(db) as store:
        rows = bench.run(
            names,
            population,
            repeats,
            store,
            threads=threads,
            sensors=sensors,
            with_scaling=with_scaling,
            address=address,
            progress=None if as_json else (lambda text: click.echo(text, err=True)),
        )
    head = (
        f"population {population} x {rows[0]['steps']} control steps of {rows[0]['substeps']} physics steps, "
        f"median of {repeats}; steps/s are physics steps; 'ratio': full episodes against the bare engine; "
        f"'ended at fall': the default, episodes stopped at the fall (generation 0, random genes)\n"
        f"{'engine':<8}{'version':<10}{'bare steps/s':>14}{'eval steps/s':>14}{'ratio':>7}"
        f"{'after fall':>12}{'ended at fall':>15}{'pop/s':>8}"
    )
    lines = [
        f"{r['backend']:<8}{r['engine_version']:<10}{r['bare_physics_steps_per_s']:>14.0f}"
        f"{r['evaluation_physics_steps_per_s']:>14.0f}{r['ratio']:>7.2f}{100 * r['steps_after_fall']:>11.0f}%"
        f"{r['termination_speedup']:>14.2f}x{r['populations_per_s']:>8.3f}"
        + (
            f"  closed loop ({sensors}): {r['closed_loop_steps_per_s'] * r['substeps']:.0f} steps/s, "
            f"{r['closed_loop_ratio']:.2f} of open loop (fastest rounds: {r['closed_loop_ratio_fastest']:.2f})"
            if r["closed_loop_ratio"] is not None
            else ""
        )
        for r in rows
    ]
    for r in rows:
        if r["scaling"] is not None:
            s = r["scaling"]
            lines.append(
                f"scaling {r['backend']}: 1 worker {s['steps_per_s']['1'] * r['substeps']:.0f}, "
                f"{s['workers']} {s['steps_per_s'][str(s['workers'])] * r['substeps']:.0f} physics steps/s: "
                f"efficiency {s['efficiency']:.2f}"
            )
        if r.get("ray_scaling") is not None:
            s = r["ray_scaling"]
            lines.append(
                f"ray scaling {r['backend']} ({s['address']}): 1 actor {s['evaluations_per_s']['1']:.1f}, "
                f"{s['workers']} actors {s['evaluations_per_s'][str(s['workers'])]:.1f} evaluations/s "
                f"(episodes end at the fall): efficiency {s['efficiency']:.2f}"
            )
    evolved = GAConfig().population  # what evolution evaluates at once
    if sensors != "none" and population < evolved:
        lines.append(
            f"closed-loop ratio at population {population}: the policy's Python cost is per control step, shared by "
            f"the episodes each worker steps side by side; at evolution's population: --population {evolved} "
            f"(docs: verification, speed)"
        )
    p = rows[0]["peer"]
    lines.append(
        "peer: Gymnasium not installed (pip install 'gymnasium[mujoco]'), comparison skipped"
        if p is None
        else f"peer: {p['env']} (Gymnasium {p['gymnasium']}, random actions, the loop a user writes, 1 core): "
        f"{p['sim_s_per_wall_s_per_core']:.0f} simulated s per wall s ({p['physics_steps_per_s_per_core']:.0f} "
        f"physics steps of {1e3 * p['physics_dt']:g} ms); gaitbench, full episodes, per core: "
        + ", ".join(
            f"{r['backend']} {r['sim_s_per_wall_s_per_core']:.0f} ({r['lead_over_peer']:.1f}x; "
            f"{r['physics_steps_per_s_per_core']:.0f} physics steps of {1e3 * r['physics_dt']:g} ms)"
            for r in rows
        )
    )
    emit(rows if len(names) > 1 or backend == "all" else rows[0], as_json, "\n".join([head, *lines]))


@main.command("accuracy")
@click.option("--backend", default="all", show_default=True, help="An engine, or all.")
@click.option(
    "--genome",
    "genome_file",
    type=click.Path(path_type=Path),
    default=None,
    help="Also roll out this genome's commands (e.g. a walking champion).",
)
@db_option()
@click.option("--json", "as_json", is_flag=True)
def accuracy_cmd(backend, genome_file, db, as_json):
    """Speed against accuracy per physics step (10, 5, 2, 1, 0.5 ms): joint-angle error against
    the same engine at 0.1 ms and against the other engines, and physics steps per second."""
    engines = check_backend(backend, allow_all=True)
    g, cfg = load_genome(genome_file) if genome_file is not None else (None, None)
    with Store(db) as store:
        r = accuracy.run(engines, store, g, cfg, str(genome_file or ""))
    fmt = lambda v: "-" if v is None else ("diverged" if v == float("inf") else f"{v:.2e}")  # noqa: E731
    lines = [
        f"episodes: {', '.join(r['episodes'])}; error: RMS joint angle (rad) against the same engine at "
        f"{1000 * r['reference_dt']:g} ms, worst episode",
        f"{'engine':<8}{'physics dt':>11}{'error':>11}{'cross-engine':>14}{'steps/s':>11}",
    ]
    lines += [
        f"{x['backend']:<8}{1000 * x['physics_dt']:>9g}ms{fmt(x['error']):>11}{fmt(x['cross_engine_error']):>14}"
        f"{x['steps_per_s']:>11.0f}"
        for x in r["rows"]
    ]
    emit({"rows": r["rows"]}, as_json, "\n".join(lines))
