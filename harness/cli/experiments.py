"""Multi-run experiments: walkers, transfer, strategies (Fig. 2). Each run is stored like
any other; rerunning a command continues where it stopped."""
from __future__ import annotations

import click

import backends

from ..core.config import EvalConfig, GAConfig
from ..core.genome import STRATEGIES
from ..run.store import Store
from ..studies import strategies as strategies_study
from ..studies import transfer, walkers
from .group import main
from .common import check_backend, db_option, emit, eval_config, eval_options, out_option


@main.group()
def experiment():
    """Multi-run experiments."""


@experiment.command("walkers")
@click.option("--backend", default="mujoco", show_default=True)
@click.option("--strategy", "strategies", type=click.Choice(STRATEGIES), multiple=True,
              help="Repeatable; default: all four.")
@eval_options
@click.option("--runs", "n_runs", type=int, default=10, show_default=True, help="Seeds 1..N per strategy.")
@click.option("--generations", type=int, default=GAConfig.generations, show_default=True)
@click.option("--population", type=int, default=GAConfig.population, show_default=True)
@db_option(None)
@out_option()
@click.option("--json", "as_json", is_flag=True)
def walkers_cmd(backend, strategies, robot, world, actuator, slope, n_runs, generations, population, db, out,
                as_json):
    """Fraction of seeded runs whose champion is a walker, per strategy (stored for the report)."""
    check_backend(backend)
    ev = eval_config(EvalConfig(), robot, world, actuator, slope)
    with Store(db) as store:
        table = walkers.run(backend, strategies or STRATEGIES, n_runs, generations, population, ev, store, out,
                            progress=not as_json)
    lines = [f"{r['strategy']:<16} walkers {r['walkers']}/{r['runs']} ({100 * r['fraction']:.0f} %, "
             f"95% CI {100 * r['ci'][0]:.0f}-{100 * r['ci'][1]:.0f} %), median best fitness {r['median_best']:.3f}"
             for r in table]
    emit(table, as_json, "\n".join(lines))


@experiment.command("transfer")
@click.option("--backends", "names", default="all", show_default=True, help="Comma-separated engines, or all.")
@click.option("--strategy", type=click.Choice(STRATEGIES), default=GAConfig.strategy, show_default=True)
@eval_options
@click.option("--runs", "n_runs", type=click.IntRange(1, 1000), default=3, show_default=True,
              help="Seeds per source engine.")
@click.option("--generations", type=click.IntRange(1, 100000), default=GAConfig.generations, show_default=True)
@click.option("--population", type=click.IntRange(2, 100000), default=GAConfig.population, show_default=True)
@db_option(None)
@out_option()
@click.option("--json", "as_json", is_flag=True)
def transfer_cmd(names, strategy, robot, world, actuator, slope, n_runs, generations, population, db, out, as_json):
    """Evolve on each engine, walk each champion on every engine: the transfer matrix
    (mean fitness, fraction of the source engine's fitness kept, walkers). Rerunning continues."""
    engines = list(backends.known()) if names == "all" else [n.strip() for n in names.split(",")]
    for name in engines:
        check_backend(name)
    ev = eval_config(EvalConfig(), robot, world, actuator, slope)
    with Store(db) as store:
        r = transfer.run(engines, n_runs, generations, population, strategy, ev, store, out, progress=not as_json)
    head = "evolved on / walked on".ljust(22) + "".join(f"{t:>20}" for t in engines)
    rows = [f"{s:<22}" + "".join(f"{r['fitness'][s][t]:>9.3f} ({100 * r['kept'][s][t]:>4.0f}%) {r['walkers'][s][t]}w"
                                 for t in engines) for s in engines]
    emit(r, as_json, "\n".join([f"mean fitness (fraction of the source engine's kept) walkers, {n_runs} "
                                f"champion(s) per cell", head, *rows]))


@experiment.command("strategies")
@click.option("--backend", default="mujoco", show_default=True)
@click.option("--strategy", "names", type=click.Choice(STRATEGIES), multiple=True,
              help="Repeatable; default: the paper's three (random, cc-seeded, adaptive).")
@eval_options
@click.option("--runs", "n_runs", type=click.IntRange(2, 10000), default=50, show_default=True)
@click.option("--generations", type=click.IntRange(1, 100000), default=GAConfig.generations, show_default=True)
@click.option("--population", type=click.IntRange(2, 100000), default=GAConfig.population, show_default=True)
@click.option("--threshold", type=float, default=1.0, show_default=True, help="Fitness for 'generations to reach'.")
@db_option(None)
@out_option()
@click.option("--json", "as_json", is_flag=True)
def strategies_cmd(backend, names, robot, world, actuator, slope, n_runs, generations, population, threshold, db,
                   out, as_json):
    """Seeded runs per strategy (paper, figure 2): best and mean fitness per generation with
    95 % bands, a summary table and Mann-Whitney U tests. Rerunning continues where it stopped."""
    check_backend(backend)
    ev = eval_config(EvalConfig(), robot, world, actuator, slope)
    names = names or ("random", "cc-seeded", "adaptive")
    with Store(db) as store:
        r = strategies_study.run(backend, names, n_runs, generations, population, ev, store, out, threshold,
                                 progress=not as_json)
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
    emit(r, as_json, "\n".join(lines))
