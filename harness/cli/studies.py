"""Commands for the single studies: census, phase (Fig. 1), gait (Fig. 3), coef-sweep, report
(robustness: .robustness)."""

from __future__ import annotations

from pathlib import Path

import click

from ..core import genome as genome_mod
from ..core.genome import GenomeError
from ..run.store import Store
from ..studies import gait, oscillation, phase, rhythm
from .common import FINITE_UNIT, check_backend, check_engine_list, db_option, emit, eval_config, fail, load_genome
from .group import main

_CENSUS = oscillation.CensusConfig()  # the census's defaults, in one place


@main.command("census")
@click.option("--mode", type=click.Choice(oscillation.MODES), default=_CENSUS.mode, show_default=True)
@click.option("--n", "n", type=click.IntRange(1, 10**7), default=_CENSUS.n, show_default=True, help="Circuits.")
@click.option("--neurons", type=click.IntRange(1, 64), default=_CENSUS.neurons, show_default=True)
@click.option("--coef", type=FINITE_UNIT, default=_CENSUS.coef, show_default=True, help="Eq. 3 (adaptive).")
@click.option(
    "--tau-max",
    type=click.FloatRange(0.5, 100.0),
    default=_CENSUS.tau_range[1],
    show_default=True,
    help="Time constants uniform in [TAU_MIN, TAU_MAX] (Beer's 10; the genome's 5).",
)
@click.option(
    "--tau-min",
    type=click.FloatRange(0.01, 100.0),
    default=_CENSUS.tau_range[0],
    show_default=True,
    help="The time constants' lower bound (Beer's 0.5).",
)
@click.option(
    "--initial-states",
    type=click.IntRange(1, 1000),
    default=_CENSUS.initial_states,
    show_default=True,
    help="Random initial states per circuit (a circuit oscillates if it does from any).",
)
@click.option(
    "--transient",
    type=click.FloatRange(0.0, 1e5),
    default=_CENSUS.transient,
    show_default=True,
    help="Time units integrated before the 50-unit window.",
)
@click.option(
    "--dt",
    type=click.FloatRange(1e-4, 1.0),
    default=_CENSUS.dt,
    show_default=True,
    help="The Euler step (time units).",
)
@click.option("--seed", type=int, default=_CENSUS.seed, show_default=True)
@db_option(None)
@click.option("--json", "as_json", is_flag=True)
def census_cmd(mode, n, neurons, coef, tau_max, tau_min, initial_states, transient, dt, seed, db, as_json):
    """Oscillation census of random circuits (Beer's protocol; reference [3]: 26.6 % of
    center-crossing and 1.2 % of random 5-neuron circuits oscillate). Stored; a rerun with
    the same settings prints the stored result."""
    if tau_min > tau_max:
        raise click.BadParameter(f"{tau_min} is above --tau-max {tau_max}", param_hint="--tau-min")
    with Store(db) as store:
        result = oscillation.run(
            oscillation.CensusConfig(
                mode=mode,
                n=n,
                neurons=neurons,
                coef=coef,
                seed=seed,
                tau_range=(tau_min, tau_max),
                initial_states=initial_states,
                transient=transient,
                dt=dt,
            ),
            store,
        )
    pct = lambda f, ci: f"{100 * f:5.1f} % (95% CI {100 * ci[0]:.1f}-{100 * ci[1]:.1f})"  # noqa: E731
    r = result
    text = (
        f"{mode}, {n} circuits of {neurons} neurons:\n"
        f"  active (Beer's criterion)       {pct(r['active_fraction'], r['active_ci95'])}\n"
        f"  periodic (measured limit cycle) {pct(r['periodic_fraction'], r['periodic_ci95'])}, "
        f"median period {r['median_period']}\n"
        f"  controller window: active       {pct(r['controller_active_fraction'], r['controller_active_ci95'])}\n"
        f"  controller window: periodic     "
        f"{pct(r['controller_periodic_fraction'], r['controller_periodic_ci95'])}\n"
        f"  controller window: o_0 - o_N/2 alternating (>= 4 sign changes) "
        f"{pct(r['controller_alternating_fraction'], r['controller_alternating_ci95'])}"
    )
    emit(result, as_json, text)


@main.command("phase")
@click.option(
    "--genome",
    "genome_file",
    type=click.Path(path_type=Path),
    default=None,
    help="A genome file (its weights and taus); default: a random center-crossing network.",
)
@click.option("--k", type=click.IntRange(2, 1000), default=20, show_default=True, help="Initial states.")
@click.option("--neurons", nargs=2, type=int, default=(0, 1), show_default=True, help="The two plotted neurons.")
@click.option("--steps", type=click.IntRange(100, 10**6), default=3000, show_default=True)
@click.option("--coef", type=FINITE_UNIT, default=0.005, show_default=True)
@click.option("--seed", type=int, default=1, show_default=True)
@db_option()
@click.option("--json", "as_json", is_flag=True, help="Include the trajectories.")
def phase_cmd(genome_file, k, neurons, steps, coef, seed, db, as_json):
    """Phase planes of one network from K initial states (paper, figure 1), center-crossing
    against adaptive biases, and the fraction of initial states ending on the same attractor."""
    g = genome_mod.load(genome_file) if genome_file is not None else None
    with Store(db) as store:
        r = phase.run(
            store, g, k=k, neurons=neurons, steps=steps, coef=coef, seed=seed, genome_file=str(genome_file or "")
        )
    text = "\n".join(
        f"{mode:<16} same attractor {100 * m['same_attractor_fraction']:5.1f} % of {k} initial states, "
        f"{m['attractors']} attractors, {100 * m['fraction_on_cycles']:.0f} % moving at the end"
        for mode, m in r["modes"].items()
    )
    emit(r, as_json, text)


@main.command("gait")
@click.argument("genome_file", type=click.Path(path_type=Path))
@click.option("--backend", default="mujoco", show_default=True, help="An engine, or all.")
@click.option("--terrain", default="flat", show_default=True, help="flat or slope:DEG (uphill along +x).")
@db_option()
@click.option("--json", "as_json", is_flag=True, help="Include phases, output traces and sampled poses.")
def gait_cmd(genome_file, backend, terrain, db, as_json):
    """The gait of a champion (paper, figure 3): step period, duty factor, stride length,
    speed, stance and swing phases of each leg, hip and knee output traces, link poses."""
    engines = check_backend(backend, allow_all=True)
    slope = gait.parse_terrain(terrain)
    g, base = load_genome(genome_file)
    with Store(db) as store:
        out = gait.run(g, str(genome_file), engines, eval_config(base, None, None, None, slope), terrain, store)
    lines = []
    for r in out:
        duty = ", ".join(f"{k} {v['duty_factor']:.2f}" for k, v in r["feet"].items())
        slip = ", ".join("-" if v["stance_slip"] is None else f"{v['stance_slip']:.2f}" for v in r["feet"].values())
        period = "-" if r["period"] is None else f"{r['period']:.2f} s"
        stride_period = "-" if r["stride_period"] is None else f"{r['stride_period']:.2f} s"
        stride = "-" if r["stride_length"] is None else f"{r['stride_length']:.2f} m"
        lines.append(
            f"{r['backend']:<7} stride period {stride_period:<8} hip period {period:<8} speed "
            f"{r['speed']:6.3f} m/s  stride {stride:<7} "
            f"duty {duty}  flight {r['flight']:.2f}  stance slip {slip} m/s  fell={r['fell']} walker={r['walker']}"
            f" (rule {r['walker_rule']})  gait {r['gait_class']}, v3 walker={r['walker_v3']}"
        )
    if len(out) > 1:  # each pair once, in the engines' order
        pairs = [
            (a["backend"], b["backend"], a["parted_from"][b["backend"]])
            for i, a in enumerate(out)
            for b in out[i + 1 :]
        ]
        lines.append(
            f"parted (a joint {out[0]['part_tolerance']} rad apart): "
            + ", ".join(f"{a}-{b} {'never' if t is None else f'{t:.2f} s'}" for a, b, t in pairs)
        )
    emit(out if backend == "all" else out[0], as_json, "\n".join(lines))


@main.command("coef-sweep")
@click.argument("genome_file", type=click.Path(path_type=Path))
@click.option("--backend", default="mujoco", show_default=True, help="An engine, or all.")
@click.option(
    "--coef",
    "coefs",
    type=FINITE_UNIT,
    multiple=True,
    help="Repeatable; default 0, 0.001, 0.0025, 0.005, 0.01, 0.02, 0.05.",
)
@db_option()
@click.option("--json", "as_json", is_flag=True)
def coef_sweep_cmd(genome_file, backend, coefs, db, as_json):
    """Rhythm control: step period and speed of an adaptive champion as coef changes at run time."""
    engines = check_backend(backend, allow_all=True)
    g, cfg = load_genome(genome_file)
    coefs = coefs or (0.0, 0.001, 0.0025, 0.005, 0.01, 0.02, 0.05)
    if g.bias_mode != "adaptive":
        raise GenomeError(f"{genome_file}: coef-sweep needs an adaptive genome (bias mode is {g.bias_mode!r})")
    with Store(db) as store:
        out = rhythm.run(g, str(genome_file), engines, cfg, coefs, store)
    lines = []
    for sweep in out:
        for r in sweep["rows"]:
            period = "-" if r["period"] is None else f"{r['period']:.2f} s"
            net = "-" if r["network_period"] is None else f"{r['network_period']:.2f} s"
            lines.append(
                f"{sweep['backend']:<7} coef {r['coef']:<7g} gait period {period:<9} network period "
                f"{net:<9} speed {r['speed']:6.3f} m/s  fell={r['fell']!s:<5} walker={r['walker']}"
            )
    emit(
        [{"backend": s["backend"], "rows": s["rows"]} for s in out]
        if backend == "all"
        else {"backend": out[0]["backend"], "rows": out[0]["rows"]},
        as_json,
        "\n".join(lines),
    )


@main.command("report")
@db_option(None)
@click.option(
    "--out", type=click.Path(dir_okay=False, path_type=Path), default=Path("results") / "report.html", show_default=True
)
@click.option("--run", "run_ids", type=int, multiple=True, help="Only these runs (repeatable).")
def report_cmd(db, out, run_ids):
    """Render the store into one self-contained HTML page (no network needed to read it)."""
    from reports.render import write

    from ..run.records import load_study

    if not Path(db).is_file():
        fail(f"--db {db}: no such store")
    study = load_study(db, set(run_ids) or None)
    unknown = sorted(set(run_ids) - {r["id"] for r in study["runs"]})
    if unknown:
        fail(f"--run {', '.join(map(str, unknown))}: no such run in {db}")
    path = write(study, out)
    click.echo(f"report: {path} ({path.stat().st_size / 1e6:.2f} MB)")


@main.command("reference")
@click.argument("params_file", required=False, type=click.Path(path_type=Path))
@click.option("--backend", default="all", show_default=True, help="Walk on an engine, several joined by ',', or all.")
@click.option(
    "--search",
    "search_on",
    default="",
    help="Tune the parameters by CMA-ES on these engines instead (ENGINE[,ENGINE...]; the worst engine's "
    "score counts), starting from PARAMS_FILE if given, else the box's centre.",
)
@click.option("--generations", type=click.IntRange(1, 100000), default=200, show_default=True, help="With --search.")
@click.option("--seed", type=int, default=2, show_default=True, help="With --search: pycma's seed.")
@click.option("--out", type=click.Path(path_type=Path), help="With --search: write the parameters found here.")
@click.option("--slope", type=float, default=None, help="Ground slope in degrees, uphill along +x.")
@click.option(
    "--set",
    "settings",
    multiple=True,
    metavar="SECTION.FIELD=VALUE",
    help="Any evaluation setting, repeatable: world.friction=0.8 (docs: reference, settings).",
)
@click.option("--json", "as_json", is_flag=True)
def reference_cmd(params_file, backend, search_on, generations, seed, out, slope, settings, as_json):
    """A hand-made walking controller (SIMBICON's state machine and balance feedback) on the biped,
    walked on each engine and judged by walker rule 3: what a walk looks like on every engine, and
    whether the biped can walk step-through at all (docs: findings, reference walk). Default
    PARAMS_FILE: examples/reference-walk.json."""
    from ..core.evaluate import Evaluator
    from ..studies import reference

    ctx = click.get_current_context()
    given = [f"--{n}" for n in ("generations", "seed", "out") if ctx.get_parameter_source(n).name == "COMMANDLINE"]
    if given and not search_on:
        fail(f"{', '.join(given)}: only with --search ENGINES (they set the search)")
    engines = check_engine_list(backend)
    cfg = eval_config(reference.config(), None, None, None, slope, settings)
    start = None if params_file is None and search_on else reference.load(params_file or reference.EXAMPLE)
    if search_on:
        tuned = check_engine_list(search_on, option="--search")
        evaluators = [Evaluator(b, cfg) for b in tuned]
        try:
            best = reference.search(
                evaluators,
                seed,
                generations,
                x0=start,
                sigma0=0.25 if start is None else 0.1,
                progress=None if as_json else _search_progress,
            )
        finally:
            for ev in evaluators:
                ev.close()
        start = best["values"]
        if out is not None:
            source = "" if params_file is None else f"{params_file} "
            cmd = f"gaitbench reference {source}--search {search_on} --generations {generations} --seed {seed}"
            provenance = {k: best[k] for k in ("generation", "score", "walks")}
            reference.save(out, start, {"command": cmd, **provenance})
    rows = []
    for b in engines:
        with Evaluator(b, cfg) as ev:
            sc, _ = reference.walk(ev, start)
            rows.append(reference.summary(b, sc.row(0)))
    lines = [_reference_line(r) for r in rows]
    emit({"parameters": dict(zip(reference.NAMES, map(float, start))), "engines": rows}, as_json, "\n".join(lines))


def _search_progress(generation: int, top: float, best: float, walks: bool) -> None:
    kept = "a version-3 walk on every engine searched" if walks else "no walk yet"
    click.echo(f"generation {generation}: best of generation {top:.3f}, kept {best:.3f} ({kept})", err=True)


def _reference_line(r: dict) -> str:
    si = "-" if r["step_time_si"] is None else f"{r['step_time_si']:.2f}"
    fails = f"  fails: {', '.join(r['walker_v3_failures'])}" if r["walker_v3_failures"] else ""
    return (
        f"{r['backend']:<7} {r['gait_class']:<8} walker v3={r['walker_v3']!s:<5} {r['distance']:5.2f} m  duty "
        f"{r['duty_factor'][0]:.2f}/{r['duty_factor'][1]:.2f}  flight {r['flight']:.3f}  double support "
        f"{r['double_support']:.2f}  step-time SI {si}  pitch {r['mean_pitch']:.2f} rad  "
        f"hip sign changes {r['hip_sign_changes']}{fails}"
    )
