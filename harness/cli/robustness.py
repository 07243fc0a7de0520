"""The robustness commands: one genome swept through perturbations on each engine
(``gaitbench robustness``), and the walker census's champions swept and compared
(``gaitbench experiment robustness``)."""

from __future__ import annotations

from pathlib import Path

import click

from ..core.genome import STRATEGIES
from ..run.store import Store
from ..studies import robustness, robustness_experiment
from .common import check_engine_list, db_option, emit, executor_options, load_genome
from .experiments import experiment
from .group import main


@main.command("robustness")
@click.argument("genome_file", type=click.Path(path_type=Path))
@click.option("--backend", default="all", show_default=True, help="An engine, several joined by ',', or all.")
@click.option(
    "--perturb",
    "names",
    multiple=True,
    type=click.Choice(list(robustness.PERTURBATIONS)),
    help="Repeatable; default: all of them.",
)
@click.option(
    "--trials",
    type=click.IntRange(1, 10000),
    default=20,
    show_default=True,
    help="Seeded trials per level (perturbations with a random part).",
)
@click.option("--seed", type=int, default=1, show_default=True)
@db_option()
@click.option("--json", "as_json", is_flag=True)
def robustness_cmd(genome_file, backend, names, trials, seed, db, as_json):
    """Sweep a genome through perturbations on each engine: the fraction of trials still
    walking and standing per level, and the tolerance (where walking falls below 50 %).
    Stored; a repeated command reuses the stored sweeps."""
    engines = check_engine_list(backend)
    g, cfg = load_genome(genome_file)
    with Store(db) as store:
        r = robustness.run(g, str(genome_file), engines, names, cfg, trials, seed, store)
    lines = [f"{'engine':<8}{'perturbation':<14}{'low':>12}{'high':>12}  unit"]
    for t in r["tolerance"]:
        side = lambda k: f"{'>' if t[k + '_censored'] else ''}{t[k]:.3g}"  # noqa: E731
        lines.append(f"{t['backend']:<8}{t['perturbation']:<14}{side('low'):>12}{side('high'):>12}  {t['unit']}")
    none = [x for x in r["rows"] if x["perturbation"] == "none"]
    lines += [f"{x['backend']}: nominal walker={bool(x['walking'])}, fitness {x['fitness'][0]:.3f}" for x in none]
    emit(r, as_json, "\n".join(lines))


@experiment.command("robustness")
@click.option(
    "--backend", default="all", show_default=True, help="Engines to judge on: one, several joined by ',', or all."
)
@click.option(
    "--perturb",
    "names",
    multiple=True,
    type=click.Choice(list(robustness.PERTURBATIONS)),
    help="Repeatable; default: " + ", ".join(robustness_experiment.DEFAULT_PERTURBATIONS) + ".",
)
@click.option(
    "--trials",
    type=click.IntRange(1, 10000),
    default=20,
    show_default=True,
    help="Seeded trials per level (perturbations with a random part).",
)
@click.option("--seed", type=int, default=1, show_default=True)
@click.option("--cell", "cells", multiple=True, help="Only champions evolved on this census cell (repeatable).")
@click.option("--strategy", "strategies", type=click.Choice(STRATEGIES), multiple=True, help="Only these (repeatable).")
@click.option(
    "--runs",
    "runs_per_group",
    type=click.IntRange(1, 10000),
    default=None,
    help="At most this many champions (lowest seeds) per census row.",
)
@click.option(
    "--group",
    "groups",
    multiple=True,
    help="Only this census row, by its label as printed ('mujoco / adaptive'; repeatable).",
)
@executor_options("the sweeps go (ray: every champion x engine x perturbation a task)")
@click.option(
    "--coef-control",
    is_flag=True,
    help="Also: each adaptive champion on every slope level at its evolved coef and at 2, 5 and 10 times "
    "it (does raising coef at run time keep it walking?); Wilcoxon signed-rank.",
)
@db_option(None)
@click.option("--json", "as_json", is_flag=True)
def experiment_robustness_cmd(
    backend,
    names,
    trials,
    seed,
    cells,
    strategies,
    runs_per_group,
    groups,
    executor,
    address,
    coef_control,
    db,
    as_json,
):
    """The walker census's champions (every stored census in --db) swept on each engine, and
    rank tests: strategies, engines of origin, engines as judges (on the standing area: the
    mean over levels of the fraction of trials still up). Stored; rerunning reuses the sweeps."""
    engines = check_engine_list(backend)
    with Store(db, create=False) as store:
        progress = (
            None
            if as_json
            else (
                lambda k, n, c: click.echo(
                    f"[{k}/{n}] swept run {c['run_id']} ({c['group']}, seed {c['seed']})", err=True
                )
            )
        )
        r = robustness_experiment.run(
            store,
            engines,
            names or robustness_experiment.DEFAULT_PERTURBATIONS,
            trials,
            seed,
            cells,
            strategies,
            runs_per_group,
            progress,
            groups,
            coef_control,
            address if executor == "ray" else None,
        )
    lines = [
        f"{len(r['champions'])} champions, {', '.join(r['perturbations'])}, {trials} trials per level; "
        f"standing area (mean over levels of the fraction still up)"
    ]
    for c in r["comparisons"]:
        med = ", ".join(f"{k} {v:.2f}" for k, v in c["medians"].items())
        lines.append(
            f"{c['question']:<18}{c['perturbation']:<8}{c['test']:<36} stat {c['statistic']:8.2f}  "
            f"p {c['p']:.3g}  medians: {med}  ({c['within']})"
        )
    cc = r.get("coef_control")
    if cc is not None:
        lines.append(
            f"coef as a run-time control: {len(cc['champions'])} adaptive champions x {len(engines)} engines, "
            f"slopes {', '.join(f'{s:g}' for s in cc['slopes'])} deg; fraction of slopes"
        )
        lines += [
            f"  coef x{c['multiplier']:g} {c['measure']:<9} {c['mean_evolved']:.2f} -> {c['mean_raised']:.2f} "
            f"({c['better']} pairs better, {c['worse']} worse of {c['pairs']}); Wilcoxon W {c['statistic']:.1f}, "
            f"p {c['p']:.3g}"
            for c in cc["comparisons"]
        ]
    emit(r, as_json, "\n".join(lines))
