"""Commands that run and keep evolutions: evolve, resume, runs, eval."""

from __future__ import annotations

import json
from pathlib import Path

import click

import backends

from ..core import profiles
from ..core.config import SELECT_BY, SELECT_RULES, ConfigError, EvalConfig, GAConfig, RunConfig
from ..core.ensemble import COMBINES
from ..core.evaluate import Evaluator, setup
from ..core.genome import STRATEGIES, GenomeError
from ..core.settings import to_dict
from ..run import evolve as evolve_mod
from ..run import presets
from ..run.champion import check_ours
from ..run.presets import DEFAULT_PRESET, MAIN_JOB_GENERATIONS, PRESETS
from ..run.select import walker_counts
from ..run.store import Store, StoreError
from ..studies import gait
from .common import (
    FINITE_UNIT,
    allow_code_change_option,
    check_engine_list,
    check_writable_dir,
    db_option,
    emit,
    eval_config,
    eval_options,
    executor_options,
    fail,
    load_genome,
    optimizer_options,
    out_option,
    sensors_option,
)
from .group import main
from .text import champion_line, summary_text


def _absolute_store(init_from: str) -> str:
    """STORE:RUN with STORE made absolute (a resumed run finds it from anywhere)."""
    if ":" not in init_from:
        return init_from
    path, run = init_from.rsplit(":", 1)
    return f"{Path(path).resolve()}:{run}"


@main.command()
@click.option(
    "--preset",
    type=click.Choice(list(PRESETS)),
    default=DEFAULT_PRESET,
    show_default=True,
    help="Fills in --sensors, --randomize, --conditions, --combine, --select-on and --select-by when they "
    "are not given: " + "; ".join(f"{k}: {p.words}" for k, p in PRESETS.items()) + " (docs: guide, commands).",
)
@click.option(
    "--backend",
    default=RunConfig.backend,
    show_default=True,
    help="Physics engine, several joined by ',' (each individual scored on each), or all.",
)
@click.option(
    "--combine",
    type=click.Choice(COMBINES),
    default=None,
    help="One fitness from several engines and conditions: the least, the mean, their mean, or the least "
    "engine's mean over the conditions [preset].",
)
@click.option(
    "--randomize",
    default=None,
    help="Domain randomisation, e.g. friction=0.6:1.2,mass=0.9:1.1,slope=-3:3 "
    "(per generation, the same for the whole population; '' for none) [preset].",
)
@click.option(
    "--conditions",
    type=click.IntRange(1, 100),
    default=None,
    help="Randomised conditions drawn per generation [preset].",
)
@click.option("--strategy", type=click.Choice(STRATEGIES), default=GAConfig.strategy, show_default=True)
@eval_options
@sensors_option(default=None)
@click.option(
    "--generations",
    type=click.IntRange(1, 100000),
    default=MAIN_JOB_GENERATIONS,
    show_default=True,
    help="The walker census's 60 (the paper's Fig. 2 protocol: 100).",
)
@optimizer_options
@click.option("--seed", type=click.IntRange(0, 2**63 - 1), default=RunConfig.seed, show_default=True)
@click.option("--coef", type=FINITE_UNIT, default=GAConfig.coef, show_default=True, help="Eq. 3 (adaptive only).")
@click.option(
    "--symmetry",
    type=click.Choice(["none", "bilateral"]),
    default=GAConfig.symmetry,
    show_default=True,
    help="bilateral: mirrored joints share genes (a left-right symmetric network; docs: reference, model).",
)
@click.option("--mutation-probability", type=FINITE_UNIT, default=GAConfig.mutation_probability, show_default=True)
@click.option(
    "--init-from",
    default="",
    metavar="STORE.sqlite:RUN_ID",
    help="Generation 0 is that stored run's next population instead of a random one (a curriculum: "
    "evolve on one engine, go on on others).",
)
@click.option(
    "--select-on",
    default=None,
    metavar="ENGINES",
    help="The champion is the candidate (the last generation, each generation's best) that a walk on "
    "these engines ranks first by --combine, not the best fitness evolved ('' for none; docs: "
    "findings, walkers) [preset].",
)
@click.option(
    "--select-by",
    type=click.Choice(SELECT_BY),
    default=None,
    help="With --select-on: rank by the combined fitness, or walkers first (the most engines a walker "
    "on, then the fitness) [preset].",
)
@db_option(None)
@out_option("Folder for champion genome files.")
@click.option(
    "--threads", type=click.IntRange(1, 1024), default=None, help="Engine worker threads (default: all cores)."
)
@executor_options("populations are evaluated")
@click.option("--json", "as_json", is_flag=True, help="Print a JSON summary.")
@click.option("--quiet", is_flag=True, help="No progress bar.")
@click.option(
    "--report/--no-report",
    default=True,
    show_default=True,
    help="Afterwards: record the champion's gait on every engine and write OUT/report.html from the store.",
)
@click.option(
    "--print-config", is_flag=True, help="Print the run's resolved settings (JSON) and stop: nothing is run or created."
)
def evolve(
    preset,
    backend,
    combine,
    randomize,
    conditions,
    strategy,
    robot,
    world,
    actuator,
    slope,
    settings,
    sensors,
    generations,
    optimizer,
    population,
    seed,
    coef,
    symmetry,
    mutation_probability,
    init_from,
    select_on,
    select_by,
    db,
    out,
    threads,
    executor,
    address,
    as_json,
    quiet,
    report,
    print_config,
):
    """Run the paper's GA (or CMA-ES) on one engine or several; store every generation; write the champion."""
    engines = check_engine_list(backend)
    cfg = presets.run_config(
        preset,
        backend=",".join(engines),
        seed=seed,
        generations=generations,
        init_from=_absolute_store(init_from),
        eval=eval_config(EvalConfig(), robot, world, actuator, slope, settings),
        sensors=sensors,
        randomize=randomize,
        conditions=conditions,
        combine=combine,
        select_by=select_by,
        select_on=",".join(check_engine_list(select_on, "--select-on")) if select_on else select_on,
        strategy=strategy,
        optimizer=optimizer,
        population=presets.population(optimizer, population),
        coef=coef,
        mutation_probability=mutation_probability,
        symmetry=symmetry,
    )
    if print_config:
        click.echo(json.dumps(to_dict(cfg), indent=2))
        return
    setup(cfg.eval)  # the robot and the settings, the engines and --out are checked before the store is created
    if cfg.init_from:
        evolve_mod.inherited_state(cfg.init_from, cfg.ga.strategy)
    for name in engines:
        backends.get(name).version()
    check_writable_dir(out)
    if Path(db).is_file():  # the run's champion file must not be another store's (a new store is checked as it goes)
        with Store(db, create=False) as store:
            check_ours(Path(out) / f"run-{store.next_run_id()}" / "champion.json", store)
    elif (Path(out) / "run-1" / "champion.json").exists():
        raise StoreError(
            f"--out: {Path(out) / 'run-1' / 'champion.json'} holds a champion of another store; "
            f"give this new store ({db}) another --out"
        )
    with Store(db) as store:
        try:
            summary = evolve_mod.evolve(
                cfg, store, out, progress=not quiet and not as_json, threads=threads, executor=executor, address=address
            )
        except KeyboardInterrupt:
            fail(
                f"interrupted; finished generations are in {db}: resume with 'gaitbench runs --db {db}' "
                "and 'gaitbench resume RUN_ID'"
            )
        if report:
            from reports.render import write

            from ..run.records import load_study

            champion, _ = load_genome(Path(summary.champion))
            gait.run(champion, summary.champion, list(backends.known()), cfg.eval, "flat", store)  # four panels
            summary.report = str(write(load_study(store.path), Path(out) / "report.html"))
    text = summary_text(summary) + (f"\nreport: {Path(summary.report).resolve()}" if report else "")
    if cfg.eval.profile != "fair":
        text += f"\nprofile: {cfg.eval.profile}, {profiles.WORDS[cfg.eval.profile]}"
    emit(summary.to_json(), as_json, text)


@main.command()
@click.argument("run_id", type=int)
@db_option(None)
@out_option()
@click.option("--json", "as_json", is_flag=True)
@click.option("--quiet", is_flag=True)
@allow_code_change_option
@executor_options("populations are evaluated")
def resume(run_id, db, out, as_json, quiet, allow_code_change, executor, address):
    """Continue an interrupted run from its last finished generation."""
    with Store(db, create=False) as store:
        summary = evolve_mod.resume(
            store,
            run_id,
            out,
            progress=not quiet and not as_json,
            allow_code_change=allow_code_change,
            executor=executor,
            address=address,
        )
    emit(summary.to_json(), as_json, summary_text(summary))


@main.command()
@click.argument("run_id", type=int)
@click.option(
    "--on",
    "engines",
    default="all",
    show_default=True,
    metavar="ENGINES",
    help="The engines whose walk chooses (several joined by ',', or all).",
)
@click.option(
    "--by",
    type=click.Choice(SELECT_BY),
    default="fitness",
    show_default=True,
    help="Rank by the combined fitness there, or walkers first (the most engines a walker on, then "
    "the fitness): OUT/run-N/champion-on-ENGINES-walkers.json.",
)
@db_option(None)
@out_option()
@click.option(
    "--threads", type=click.IntRange(1, 1024), default=None, help="Engine worker threads (default: all cores)."
)
@click.option("--json", "as_json", is_flag=True)
def select(run_id, engines, by, db, out, threads, as_json):
    """Choose a stored run's champion again by a walk on other engines (evolve --select-on, after
    the fact): OUT/run-N/champion-on-ENGINES.json beside its own; the run is not changed."""
    names = check_engine_list(engines, "--on")
    check_writable_dir(out)
    with Store(db, create=False) as store:
        try:
            path, scores = evolve_mod.reselect(store, run_id, names, out, threads, by=by)
        except KeyboardInterrupt:
            fail(f"interrupted; run {run_id} is unchanged: run select again (the walk is redone)")
        counts = walker_counts(store, run_id, ",".join(names))
    c = {**scores, "champion": str(path), **counts}
    lines = [champion_line(e, f"  on {e['backend']}") for e in scores["engines"]]
    per = ", ".join(f"{e} {n}" for e, n in counts["walkers"].items())
    ranked = SELECT_RULES[by].words.format(combine=scores["combine"])
    emit(
        c,
        as_json,
        "\n".join(
            [
                f"run {run_id}: selected on {','.join(names)} ({ranked}), combined fitness "
                f"{scores['fitness']:.3f}, walker on all: {scores['walker']}",
                *lines,
                f"candidates {counts['candidates']}: walkers {per}; on all {counts['walkers_on_all']}",
                f"champion: {Path(path).resolve()}",
            ]
        ),
    )


@main.command()
@db_option(None)
@click.option("--json", "as_json", is_flag=True)
def runs(db, as_json):
    """List the runs in the store."""
    with Store(db, create=False) as store:
        rows = store.runs()
    lines = [
        f"{r['id']:>4} {r['status']:<9} {r['backend']:<7} {r['strategy']:<16} {r['world']:<7} "
        f"seed {r['seed']:<5} gens {r['generations']:<5} best {r['best'] if r['best'] is None else round(r['best'], 3)}"
        for r in rows
    ]
    emit(rows, as_json, "\n".join(lines) or "no runs")


@main.command("eval")
@click.argument("genome_file", type=click.Path(path_type=Path))
@click.option("--backend", default="mujoco", show_default=True, help="An engine, several joined by ',', or all.")
@eval_options
@click.option("--json", "as_json", is_flag=True, help="One object; a list of them with --backend all.")
def eval_cmd(genome_file, backend, robot, world, actuator, slope, settings, as_json):
    """Walk a saved genome with the evaluation settings stored in it (options override them)."""
    engines = check_engine_list(backend)
    g, base = load_genome(genome_file, settings)
    if world is None and not g.evaluation:
        world = g.world
    cfg = eval_config(base, robot, world, actuator, slope, settings)
    results = []
    for name in engines:
        try:
            ev = Evaluator(name, cfg)
        except ConfigError as exc:  # the genome's evaluation settings do not fit the robot
            raise GenomeError(f"{genome_file}: evaluation: {exc}") from None
        with ev:
            row = ev.evaluate_genome(g).scores.row(0)
            results.append(
                {
                    "backend": name,
                    "engine_version": ev.version(),
                    "genome": str(genome_file),
                    "world": cfg.world.world,
                    **row,
                }
            )
    text = "\n".join(
        f"{r['backend']:<7} {r['engine_version']:<12} fitness {r['fitness']:7.3f}  distance "
        f"{r['distance']:6.3f} m  fell={r['fell']!s:<5} diverged={r['diverged']!s:<5} "
        f"walker={r['walker']}"
        + ("" if r["walker"] else f" ({', '.join(r['walker_failures'])})")
        + f" rule {r['walker_rule']}; gait {r['gait_class']}"
        + ("" if r["walker_rule"] >= 3 else f", v3 walker={r['walker_v3']}")
        for r in results
    )
    emit(results if len(engines) > 1 or backend == "all" else results[0], as_json, text)
