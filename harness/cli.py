"""gaitbench: the command line. Every subcommand has --help; --json prints machine output.

Errors a user can fix (bad input, unknown or missing engine, out-of-range
parameters) print one line naming the file, field or option and exit with 2.
"""
from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import click

import backends
from backends.base import BackendError

from . import genome as genome_mod
from .config import ConfigError, EvalConfig, GAConfig, RunConfig, from_dict, to_dict
from .genome import STRATEGIES, GenomeError
from .store import DEFAULT_DB, Store, StoreError
from .urdf_check import UrdfError

USER_ERRORS = (BackendError, ConfigError, GenomeError, StoreError, UrdfError)


def _fail(message: str) -> None:
    click.echo(f"gaitbench: error: {message}", err=True)
    sys.exit(2)


class _Group(click.Group):
    """Turns the user-fixable errors of any subcommand into one line and exit status 2."""

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except USER_ERRORS as exc:
            _fail(str(exc))


def _emit(obj, as_json: bool, text: str) -> None:
    click.echo(json.dumps(obj, indent=2, default=_jsonable) if as_json else text)


def _jsonable(x):
    if hasattr(x, "tolist"):
        return x.tolist()
    if dataclasses.is_dataclass(x):
        return dataclasses.asdict(x)
    raise TypeError(f"not serialisable: {type(x).__name__}")


def _load_genome(path: Path):
    """A genome file and the evaluation configuration stored in it (the defaults if none)."""
    g = genome_mod.load(path)
    try:
        return g, (from_dict(EvalConfig, g.evaluation, "evaluation") if g.evaluation else EvalConfig())
    except (ConfigError, BackendError, TypeError) as exc:
        raise GenomeError(f"{path}: evaluation: {exc}") from None


def _store_result(db: Path, kind: str, config: dict, result) -> None:
    """Keep an experiment's result in the store (replacing one with the same settings)."""
    with Store(db) as store:
        store.save_experiment(kind, config, json.loads(json.dumps(result, default=_jsonable)))


def _check_backend(name: str, allow_all: bool = False) -> list:
    """The engines a --backend value names ('all' = every known engine, where allowed)."""
    if allow_all and name == "all":
        return list(backends.known())
    if name not in backends.known():
        extra = " (or all)" if allow_all else ""
        raise BackendError(f"unknown backend {name!r}; known: {', '.join(backends.known())}{extra}")
    return [name]


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
def main():
    """Evolve CTRNN gaits for a URDF biped and compare them across physics engines."""


@main.command("backends")
@click.option("--json", "as_json", is_flag=True, help="Print a JSON list.")
def backends_cmd(as_json):
    """List each engine, whether it is available here, and its version."""
    rows = backends.available()
    lines = [f"{r['name']:<8} {'yes' if r['available'] else 'no ':<4} {r['version'] or r.get('hint', '')}"
             for r in rows]
    _emit(rows, as_json, "engine   ok   version\n" + "\n".join(lines))


def _eval_options(f):
    f = click.option("--robot", type=click.Path(dir_okay=False, path_type=Path), default=None,
                     help="Any URDF that passes check-urdf (default: the paper's biped).")(f)
    f = click.option("--world", type=click.Choice(["planar", "3d"]), default=None,
                     help="Sagittal-plane (planar) or floating-base (3d) robot.")(f)
    f = click.option("--actuator", type=click.Choice(["spring", "velocity"]), default=None,
                     help="Joint actuator model (README: Actuators).")(f)
    f = click.option("--slope", type=float, default=None, help="Ground slope in degrees, uphill along +x.")(f)
    return f


def _eval_config(base: EvalConfig, robot, world, actuator, slope) -> EvalConfig:
    w = base.world
    w = dataclasses.replace(w, world=world or w.world, slope_deg=w.slope_deg if slope is None else slope)
    a = base.actuator if actuator is None else dataclasses.replace(base.actuator, model=actuator)
    r = base.robot if robot is None else str(robot)
    return dataclasses.replace(base, robot=r, world=w, actuator=a)


@main.command()
@click.option("--backend", default="mujoco", show_default=True, help="Physics engine.")
@click.option("--strategy", type=click.Choice(STRATEGIES), default=GAConfig.strategy, show_default=True)
@_eval_options
@click.option("--generations", type=int, default=GAConfig.generations, show_default=True)
@click.option("--population", type=int, default=GAConfig.population, show_default=True)
@click.option("--seed", type=int, default=RunConfig.seed, show_default=True)
@click.option("--coef", type=float, default=GAConfig.coef, show_default=True, help="Eq. 3 (adaptive only).")
@click.option("--mutation-probability", type=float, default=GAConfig.mutation_probability, show_default=True)
@click.option("--db", type=click.Path(dir_okay=False, path_type=Path), default=DEFAULT_DB, show_default=True)
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=Path("results"),
              show_default=True, help="Folder for champion genome files.")
@click.option("--threads", type=int, default=None, help="Engine worker threads (default: all cores).")
@click.option("--json", "as_json", is_flag=True, help="Print a JSON summary.")
@click.option("--quiet", is_flag=True, help="No progress bar.")
@click.option("--report/--no-report", default=True, show_default=True,
              help="Afterwards: record the champion's gait and write OUT/report.html from the store.")
def evolve(backend, strategy, robot, world, actuator, slope, generations, population, seed, coef,
           mutation_probability, db, out, threads, as_json, quiet, report):
    """Run the paper's GA on one engine; store every generation; write the champion."""
    from .evolve import evolve as run_evolution

    _check_backend(backend)
    ga = GAConfig(strategy=strategy, generations=generations, population=population, coef=coef,
                  mutation_probability=mutation_probability)
    cfg = RunConfig(backend=backend, seed=seed, ga=ga, eval=_eval_config(EvalConfig(), robot, world, actuator, slope))
    with Store(db) as store:
        try:
            summary = run_evolution(cfg, store, out, progress=not quiet and not as_json, threads=threads)
        except KeyboardInterrupt:
            _fail(f"interrupted; finished generations are in {db}: resume with 'gaitbench runs --db {db}' "
                  "and 'gaitbench resume RUN_ID'")
        if report:
            summary.report = str(_champion_report(store, summary, cfg, out))
    text = _summary_text(summary) + (f"\nreport: {Path(summary.report).resolve()}" if report else "")
    _emit(summary.to_json(), as_json, text)


def _champion_report(store, summary, cfg, out: Path) -> Path:
    """Record the champion's gait on its engine, then render the whole store to OUT/report.html."""
    from reports.render import render

    from .evaluate import Evaluator
    from .gait import analyse
    from .report_data import load_study

    g = genome_mod.load(summary.champion)
    with Evaluator(cfg.backend, cfg.eval) as ev:
        r = analyse(ev.evaluate_genome(g, record_links=True), ev)
        r.update(backend=cfg.backend, terrain="flat")
    store.save_experiment("gait", {"genome": summary.champion, "backend": cfg.backend, "terrain": "flat"}, r)
    path = Path(out) / "report.html"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(render(load_study(store.path)))
    return path


def _summary_text(s) -> str:
    c = s.champion_scores
    verdict = "WALKER" if c["walker"] else "not a walker"
    return (f"run {s.run_id} ({s.backend} {s.engine_version}, {s.strategy}, {s.world}, seed {s.seed}): "
            f"best fitness {s.best_fitness:.3f} in {len(s.history)} generations, {s.seconds:.1f} s, "
            f"{s.evaluations_per_second:.0f} evaluations/s\n"
            f"champion: {c['distance']:.2f} m, fell={c['fell']}, hip sign changes {c['hip_sign_changes']}, "
            f"halves {c['half_distances'][0]:.2f}/{c['half_distances'][1]:.2f} m, "
            f"height error {c['height_error']:.3f} m -> {verdict}\n"
            f"results: {Path(s.db).resolve()}\nchampion: {Path(s.champion).resolve()}")


@main.command()
@click.argument("run_id", type=int)
@click.option("--db", type=click.Path(dir_okay=False, path_type=Path), default=DEFAULT_DB, show_default=True)
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=Path("results"), show_default=True)
@click.option("--json", "as_json", is_flag=True)
@click.option("--quiet", is_flag=True)
def resume(run_id, db, out, as_json, quiet):
    """Continue an interrupted run from its last finished generation."""
    from .evolve import resume as resume_run

    with Store(db) as store:
        summary = resume_run(store, run_id, out, progress=not quiet and not as_json)
    _emit(summary.to_json(), as_json, _summary_text(summary))


@main.command()
@click.option("--db", type=click.Path(dir_okay=False, path_type=Path), default=DEFAULT_DB, show_default=True)
@click.option("--json", "as_json", is_flag=True)
def runs(db, as_json):
    """List the runs in the store."""
    if not Path(db).exists():
        raise StoreError(f"{db}: no such store")
    with Store(db) as store:
        rows = store.runs()
    lines = [f"{r['id']:>4} {r['status']:<9} {r['backend']:<7} {r['strategy']:<16} {r['world']:<7} "
             f"seed {r['seed']:<5} gens {r['generations']:<5} best {r['best'] if r['best'] is None else round(r['best'], 3)}"
             for r in rows]
    _emit(rows, as_json, "\n".join(lines) or "no runs")


@main.command("eval")
@click.argument("genome_file", type=click.Path(path_type=Path))
@click.option("--backend", default="mujoco", show_default=True, help="An engine, or all.")
@_eval_options
@click.option("--json", "as_json", is_flag=True, help="One object; a list of them with --backend all.")
def eval_cmd(genome_file, backend, robot, world, actuator, slope, as_json):
    """Walk a saved genome with the evaluation settings stored in it (options override them)."""
    from .evaluate import Evaluator

    engines = _check_backend(backend, allow_all=True)
    g, base = _load_genome(genome_file)
    if world is None and not g.evaluation:
        world = g.world
    cfg = _eval_config(base, robot, world, actuator, slope)
    results = []
    for name in engines:
        with Evaluator(name, cfg) as ev:
            row = ev.evaluate_genome(g).scores.row(0)
            results.append({"backend": name, "engine_version": ev.version(), "genome": str(genome_file),
                            "world": cfg.world.world, **row})
    text = "\n".join(f"{r['backend']:<7} {r['engine_version']:<12} fitness {r['fitness']:7.3f}  distance "
                     f"{r['distance']:6.3f} m  fell={r['fell']!s:<5} diverged={r['diverged']!s:<5} "
                     f"walker={r['walker']}" for r in results)
    _emit(results if backend == "all" else results[0], as_json, text)


@main.command("check-urdf")
@click.argument("urdf", type=click.Path(path_type=Path))
def check_urdf(urdf):
    """Validate a URDF: one line per problem (file, element, attribute); exit 1 if any."""
    from backends.urdf_info import read_tree

    from .urdf_check import check

    problems = check(urdf)
    if problems:
        for p in problems:
            click.echo(p, err=True)
        sys.exit(1)
    tree = read_tree(urdf)
    click.echo(f"{urdf}: ok; root '{tree.root}', base '{tree.base}'; motor order (one neuron each): "
               f"{', '.join(tree.actuated)}")


@main.command("conformance")
@click.option("--backend", default="all", show_default=True, help="An engine, or all.")
@click.option("--robot", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="A floating-base URDF (default: the paper's biped).")
@click.option("--db", type=click.Path(dir_okay=False, path_type=Path), default=DEFAULT_DB, show_default=True,
              help="The result is stored here (for reports).")
@click.option("--json", "as_json", is_flag=True)
def conformance_cmd(backend, robot, db, as_json):
    """Cross-engine checks (import parity, free fall, hanging open loop, limits, standing,
    determinism); exit status 1 when any check fails."""
    from . import conformance

    engines = _check_backend(backend, allow_all=True)
    if robot is not None:
        from .urdf_check import validate

        validate(robot)
    rows = conformance.run(engines, robot)
    _store_result(db, "conformance", {"backends": engines, "robot": str(robot or "")}, {"checks": rows})
    width = max(len(r["name"]) for r in rows)
    text = "\n".join(f"{r['name']:<{width}}  {r['backends']:<14} {r['value']:>10.3g}  <= {r['limit']:<8.3g} "
                     f"{'ok' if r['passed'] else 'FAIL'}" for r in rows)
    _emit({"checks": rows}, as_json, text)
    if not all(r["passed"] for r in rows):
        sys.exit(1)


@main.command("bench")
@click.option("--backend", default="mujoco", show_default=True, help="An engine, or all.")
@click.option("--population", type=int, default=100, show_default=True)
@click.option("--repeats", type=int, default=5, show_default=True)
@click.option("--threads", type=int, default=None, help="Engine worker threads (default: all cores).")
@click.option("--db", type=click.Path(dir_okay=False, path_type=Path), default=DEFAULT_DB, show_default=True,
              help="The result is stored here (for reports).")
@click.option("--json", "as_json", is_flag=True)
def bench_cmd(backend, population, repeats, threads, db, as_json):
    """Population evaluation speed as a ratio to the bare engine, measured in the same run."""
    from .bench import bench

    names = _check_backend(backend, allow_all=True)
    rows = [bench(name, population, repeats, threads=threads) for name in names]
    _store_result(db, "bench", {"backends": names, "population": population, "repeats": repeats}, {"rows": rows})
    head = (f"population {population} x {rows[0]['steps']} physics steps, median of {repeats}\n"
            f"{'engine':<8}{'version':<10}{'bare steps/s':>14}{'eval steps/s':>14}{'ratio':>7}{'pop/s':>8}")
    lines = [f"{r['backend']:<8}{r['engine_version']:<10}{r['bare_steps_per_s']:>14.0f}"
             f"{r['evaluation_steps_per_s']:>14.0f}{r['ratio']:>7.2f}{r['populations_per_s']:>8.3f}" for r in rows]
    _emit(rows if backend == "all" else rows[0], as_json, "\n".join([head, *lines]))


@main.command("census")
@click.option("--mode", type=click.Choice(["random", "center-crossing", "adaptive"]), default="center-crossing",
              show_default=True)
@click.option("--n", "n", type=click.IntRange(1, 10**7), default=10000, show_default=True, help="Circuits.")
@click.option("--neurons", type=click.IntRange(1, 64), default=5, show_default=True)
@click.option("--coef", type=click.FloatRange(0, 1), default=0.005, show_default=True, help="Eq. 3 (adaptive).")
@click.option("--seed", type=int, default=1, show_default=True)
@click.option("--db", type=click.Path(dir_okay=False, path_type=Path), default=DEFAULT_DB, show_default=True)
@click.option("--json", "as_json", is_flag=True)
def census_cmd(mode, n, neurons, coef, seed, db, as_json):
    """Oscillation census of random circuits (Beer's protocol; reference [3]: 26.6 % of
    center-crossing and 1.2 % of random 5-neuron circuits oscillate). Stored; a rerun with
    the same settings prints the stored result."""
    from dataclasses import asdict

    from .oscillation import CensusConfig, census

    cfg = CensusConfig(mode=mode, n=n, neurons=neurons, coef=coef, seed=seed)
    key = asdict(cfg)
    with Store(db) as store:
        result = store.experiment("census", key)
        if result is None:
            result = census(cfg)
            store.save_experiment("census", key, result)
    pct = lambda f, ci: f"{100 * f:5.1f} % (95% CI {100 * ci[0]:.1f}-{100 * ci[1]:.1f})"  # noqa: E731
    text = (f"{mode}, {n} circuits of {neurons} neurons:\n"
            f"  active (Beer's criterion)       {pct(result['active_fraction'], result['active_ci95'])}\n"
            f"  periodic (measured limit cycle) {pct(result['periodic_fraction'], result['periodic_ci95'])}, "
            f"median period {result['median_period']}\n"
            f"  controller window: active       {pct(result['controller_active_fraction'], result['controller_active_ci95'])}\n"
            f"  controller window: periodic     "
            f"{pct(result['controller_periodic_fraction'], result['controller_periodic_ci95'])}")
    _emit(result, as_json, text)


@main.command("phase")
@click.option("--genome", "genome_file", type=click.Path(path_type=Path), default=None,
              help="A genome file (its weights and taus); default: a random center-crossing network.")
@click.option("--k", type=click.IntRange(2, 1000), default=20, show_default=True, help="Initial states.")
@click.option("--neurons", nargs=2, type=int, default=(0, 1), show_default=True, help="The two plotted neurons.")
@click.option("--steps", type=click.IntRange(100, 10**6), default=3000, show_default=True)
@click.option("--coef", type=click.FloatRange(0, 1), default=0.005, show_default=True)
@click.option("--seed", type=int, default=1, show_default=True)
@click.option("--db", type=click.Path(dir_okay=False, path_type=Path), default=DEFAULT_DB, show_default=True,
              help="The result is stored here (for reports).")
@click.option("--json", "as_json", is_flag=True, help="Include the trajectories.")
def phase_cmd(genome_file, k, neurons, steps, coef, seed, db, as_json):
    """Phase planes of one network from K initial states (paper, figure 1), center-crossing
    against adaptive biases, and the fraction of initial states ending on the same attractor."""
    from .phase import phase, random_center_crossing

    if genome_file is not None:
        g = genome_mod.load(genome_file)
        w, tau = g.weights, g.taus
    else:
        w, tau = random_center_crossing(6, seed)
    for i in neurons:
        if not 0 <= i < w.shape[0]:
            raise ConfigError(f"--neurons: {i} is not a neuron of a {w.shape[0]}-neuron network")
    r = phase(w, tau, k=k, neurons=neurons, steps=steps, coef=coef, seed=seed)
    _store_result(db, "phase", {"genome": str(genome_file or ""), "k": k, "neurons": list(neurons), "steps": steps,
                                "coef": coef, "seed": seed}, r)
    text = "\n".join(f"{mode:<16} same attractor {100 * m['same_attractor_fraction']:5.1f} % of {k} initial states, "
                     f"{m['attractors']} attractors, {100 * m['fraction_on_cycles']:.0f} % moving at the end"
                     for mode, m in r["modes"].items())
    if not as_json:
        _emit(None, False, text)
    else:
        _emit(r, True, "")


@main.command("gait")
@click.argument("genome_file", type=click.Path(path_type=Path))
@click.option("--backend", default="mujoco", show_default=True, help="An engine, or all.")
@click.option("--terrain", default="flat", show_default=True, help="flat or slope:DEG (uphill along +x).")
@click.option("--db", type=click.Path(dir_okay=False, path_type=Path), default=DEFAULT_DB, show_default=True,
              help="The result is stored here (for reports).")
@click.option("--json", "as_json", is_flag=True, help="Include phases, output traces and sampled poses.")
def gait_cmd(genome_file, backend, terrain, db, as_json):
    """The gait of a champion (paper, figure 3): step period, duty factor, stride length,
    speed, stance and swing phases of each leg, hip and knee output traces, link poses."""
    from .evaluate import Evaluator
    from .gait import analyse

    engines = _check_backend(backend, allow_all=True)
    slope = 0.0
    if terrain != "flat":
        kind, _, deg = terrain.partition(":")
        try:
            slope = float(deg)
        except ValueError:
            slope = None
        if kind != "slope" or slope is None:
            raise ConfigError(f"--terrain: expected flat or slope:DEG, got {terrain!r}")
    g, base = _load_genome(genome_file)
    cfg = _eval_config(base, None, None, None, slope)
    out, lines = [], []
    for name in engines:
        with Evaluator(name, cfg) as ev:
            r = analyse(ev.evaluate_genome(g, record_links=True), ev)
        r["backend"], r["terrain"] = name, terrain
        out.append(r)
        _store_result(db, "gait", {"genome": str(genome_file), "backend": name, "terrain": terrain}, r)
        duty = ", ".join(f"{k} {v['duty_factor']:.2f}" for k, v in r["feet"].items())
        slip = ", ".join("-" if v["stance_slip"] is None else f"{v['stance_slip']:.2f}" for v in r["feet"].values())
        period = "-" if r["period"] is None else f"{r['period']:.2f} s"
        stride = "-" if r["stride_length"] is None else f"{r['stride_length']:.2f} m"
        lines.append(f"{name:<7} period {period:<8} speed {r['speed']:6.3f} m/s  stride {stride:<7} "
                     f"duty {duty}  stance slip {slip} m/s  fell={r['fell']} walker={r['walker']}")
    _emit(out if backend == "all" else out[0], as_json, "\n".join(lines))


@main.command("coef-sweep")
@click.argument("genome_file", type=click.Path(path_type=Path))
@click.option("--backend", default="mujoco", show_default=True, help="An engine, or all.")
@click.option("--coef", "coefs", type=click.FloatRange(0, 1), multiple=True,
              help="Repeatable; default 0, 0.001, 0.0025, 0.005, 0.01, 0.02, 0.05.")
@click.option("--db", type=click.Path(dir_okay=False, path_type=Path), default=DEFAULT_DB, show_default=True,
              help="The result is stored here (for reports).")
@click.option("--json", "as_json", is_flag=True)
def coef_sweep_cmd(genome_file, backend, coefs, db, as_json):
    """Rhythm control: step period and speed of an adaptive champion as coef changes at run time."""
    from .evaluate import Evaluator
    from .rhythm import coef_sweep

    engines = _check_backend(backend, allow_all=True)
    g, cfg = _load_genome(genome_file)
    coefs = coefs or (0.0, 0.001, 0.0025, 0.005, 0.01, 0.02, 0.05)
    if g.bias_mode != "adaptive":
        raise GenomeError(f"{genome_file}: coef-sweep needs an adaptive genome (bias mode is {g.bias_mode!r})")
    out, lines = [], []
    for name in engines:
        with Evaluator(name, cfg) as ev:
            rows = coef_sweep(g, ev, coefs)
        out.append({"backend": name, "rows": rows})
        _store_result(db, "coef-sweep", {"genome": str(genome_file), "backend": name, "coefs": list(coefs)},
                      {"backend": name, "genome": str(genome_file), "rows": rows})
        for r in rows:
            period = "-" if r["period"] is None else f"{r['period']:.2f} s"
            net = "-" if r["network_period"] is None else f"{r['network_period']:.2f} s"
            lines.append(f"{name:<7} coef {r['coef']:<7g} gait period {period:<9} network period {net:<9} "
                         f"speed {r['speed']:6.3f} m/s  "
                         f"fell={r['fell']!s:<5} walker={r['walker']}")
    _emit(out if backend == "all" else out[0], as_json, "\n".join(lines))


@main.command("report")
@click.option("--db", type=click.Path(dir_okay=False, path_type=Path), default=DEFAULT_DB, show_default=True)
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=Path("results") / "report.html",
              show_default=True)
@click.option("--run", "run_ids", type=int, multiple=True, help="Only these runs (repeatable).")
def report_cmd(db, out, run_ids):
    """Render the store into one self-contained HTML page (no network needed to read it)."""
    from reports.render import render

    from .report_data import load_study

    html = render(load_study(db, set(run_ids) or None))
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(html)
    click.echo(f"report: {out} ({len(html) / 1e6:.2f} MB)")


@main.group()
def experiment():
    """Multi-run experiments."""


@experiment.command("walkers")
@click.option("--backend", default="mujoco", show_default=True)
@click.option("--strategy", "strategies", type=click.Choice(STRATEGIES), multiple=True,
              help="Repeatable; default: all four.")
@_eval_options
@click.option("--runs", "n_runs", type=int, default=10, show_default=True, help="Seeds 1..N per strategy.")
@click.option("--generations", type=int, default=GAConfig.generations, show_default=True)
@click.option("--population", type=int, default=GAConfig.population, show_default=True)
@click.option("--db", type=click.Path(dir_okay=False, path_type=Path), default=DEFAULT_DB, show_default=True)
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=Path("results"), show_default=True)
@click.option("--json", "as_json", is_flag=True)
def walkers(backend, strategies, robot, world, actuator, slope, n_runs, generations, population, db, out, as_json):
    """Fraction of seeded runs whose champion is a walker, per strategy."""
    from .experiments import walker_census

    _check_backend(backend)
    ev = _eval_config(EvalConfig(), robot, world, actuator, slope)
    with Store(db) as store:
        table = walker_census(backend, strategies or STRATEGIES, n_runs, generations, population, ev, store, out,
                              progress=not as_json)
    lines = [f"{r['strategy']:<16} walkers {r['walkers']}/{r['runs']} ({100 * r['fraction']:.0f} %, "
             f"95% CI {100 * r['ci'][0]:.0f}-{100 * r['ci'][1]:.0f} %), median best fitness {r['median_best']:.3f}"
             for r in table]
    _emit(table, as_json, "\n".join(lines))


@experiment.command("transfer")
@click.option("--backends", "names", default="all", show_default=True, help="Comma-separated engines, or all.")
@click.option("--strategy", type=click.Choice(STRATEGIES), default=GAConfig.strategy, show_default=True)
@_eval_options
@click.option("--runs", "n_runs", type=click.IntRange(1, 1000), default=3, show_default=True,
              help="Seeds per source engine.")
@click.option("--generations", type=click.IntRange(1, 100000), default=GAConfig.generations, show_default=True)
@click.option("--population", type=click.IntRange(2, 100000), default=GAConfig.population, show_default=True)
@click.option("--db", type=click.Path(dir_okay=False, path_type=Path), default=DEFAULT_DB, show_default=True)
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=Path("results"), show_default=True)
@click.option("--json", "as_json", is_flag=True)
def transfer_cmd(names, strategy, robot, world, actuator, slope, n_runs, generations, population, db, out, as_json):
    """Evolve on each engine, walk each champion on every engine: the transfer matrix
    (mean fitness, fraction of the source engine's fitness kept, walkers). Rerunning continues."""
    from .experiments import transfer

    engines = list(backends.known()) if names == "all" else [n.strip() for n in names.split(",")]
    for name in engines:
        _check_backend(name)
    ev = _eval_config(EvalConfig(), robot, world, actuator, slope)
    with Store(db) as store:
        r = transfer(engines, n_runs, generations, population, strategy, ev, store, out, progress=not as_json)
        store.save_experiment("transfer", {"engines": engines, "runs": n_runs, "generations": generations,
                                           "population": population, "strategy": strategy, "eval": to_dict(ev)}, r)
    head = "evolved on / walked on".ljust(22) + "".join(f"{t:>20}" for t in engines)
    rows = [f"{s:<22}" + "".join(f"{r['fitness'][s][t]:>9.3f} ({100 * r['kept'][s][t]:>4.0f}%) {r['walkers'][s][t]}w"
                                 for t in engines) for s in engines]
    _emit(r, as_json, "\n".join([f"mean fitness (fraction of the source engine's kept) walkers, {n_runs} "
                                  f"champion(s) per cell", head, *rows]))


@experiment.command("strategies")
@click.option("--backend", default="mujoco", show_default=True)
@click.option("--strategy", "names", type=click.Choice(STRATEGIES), multiple=True,
              help="Repeatable; default: the paper's three (random, cc-seeded, adaptive).")
@_eval_options
@click.option("--runs", "n_runs", type=click.IntRange(2, 10000), default=50, show_default=True)
@click.option("--generations", type=click.IntRange(1, 100000), default=GAConfig.generations, show_default=True)
@click.option("--population", type=click.IntRange(2, 100000), default=GAConfig.population, show_default=True)
@click.option("--threshold", type=float, default=1.0, show_default=True, help="Fitness for 'generations to reach'.")
@click.option("--db", type=click.Path(dir_okay=False, path_type=Path), default=DEFAULT_DB, show_default=True)
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=Path("results"), show_default=True)
@click.option("--json", "as_json", is_flag=True)
def strategies_cmd(backend, names, robot, world, actuator, slope, n_runs, generations, population, threshold, db,
                   out, as_json):
    """Seeded runs per strategy (paper, figure 2): best and mean fitness per generation with
    95 % bands, a summary table and Mann-Whitney U tests. Rerunning continues where it stopped."""
    from .experiments import strategies

    _check_backend(backend)
    ev = _eval_config(EvalConfig(), robot, world, actuator, slope)
    with Store(db) as store:
        names = names or ("random", "cc-seeded", "adaptive")
        r = strategies(backend, names, n_runs, generations, population, ev, store, out, threshold,
                       progress=not as_json)
        store.save_experiment("strategies", {"backend": backend, "strategies": list(names), "runs": n_runs,
                                             "generations": generations, "population": population,
                                             "threshold": threshold, "eval": to_dict(ev)}, r)
    cps = list(next(iter(r["strategies"].values()))["best_at"])
    lines = [f"{'strategy':<16}" + "".join(f"{'best@' + g:>10}" for g in cps) + f"{'gens to ' + str(threshold):>14}"
             f"{'walkers':>9}{'gen-0 active':>14}{'gen-0 periodic':>16}"]
    for name, v in r["strategies"].items():
        med = v["median_generations_to_threshold"]
        lines.append(f"{name:<16}" + "".join(f"{v['best_at'][g]:>10.3f}" for g in cps)
                     + f"{'-' if med is None else f'{med:.0f}':>14}{v['walker_runs']:>6}/{n_runs:<2}"
                     f"{100 * v['generation0_oscillating']['active']:>13.0f}%"
                     f"{100 * v['generation0_oscillating']['periodic']:>15.0f}%")
    lines += [f"Mann-Whitney U {t['a']} vs {t['b']}: U = {t['U']:.1f}, p = {t['p']:.3g}" for t in r["mann_whitney"]]
    _emit(r, as_json, "\n".join(lines))


if __name__ == "__main__":
    main()
