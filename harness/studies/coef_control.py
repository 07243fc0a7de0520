"""Coef as a run-time control on a slope (the paper's claim 4): does raising the
adaptation coefficient of Eq. 3 at run time keep a flat-ground adaptive gait walking on slopes?

Per adaptive champion and engine: each slope of the robustness sweep's ``slope`` levels (the
flat level left out) walked at the champion's evolved coef and at multiples of it
(``MULTIPLIERS``; one deterministic episode each, ``rhythm.coef_sweep``). Per multiplier, the
fraction of those slopes on which the champion walks (walker rule) and stays up. The
comparison, per multiplier: Wilcoxon signed-rank over the (champion, engine) pairs of the
raised coef's fraction against the evolved coef's (two-sided; pairs with no difference
dropped, scipy's default). Each (champion, engine) is stored as kind 'coef-slope-part' and
reused.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..core.config import EvalConfig
from ..core.evaluate import Evaluator
from ..core.settings import to_dict
from ..core.stats import wilcoxon
from .rhythm import coef_sweep
from .robustness import PERTURBATIONS

MULTIPLIERS = (1.0, 2.0, 5.0, 10.0)
SLOPES = tuple(level for level in PERTURBATIONS["slope"].levels if level != 0.0)


def walk(
    genome, genome_key: str, engine: str, cfg: EvalConfig, store, slopes=SLOPES, multipliers=MULTIPLIERS
) -> list[dict]:
    """Rows {slope, multiplier, coef, walker, standing, fitness, distance} of one champion on
    one engine (stored and reused)."""
    key = {
        "genome": genome_key,
        "backend": engine,
        "slopes": list(slopes),
        "multipliers": list(multipliers),
        "eval": to_dict(cfg),
    }
    part = store.experiment("coef-slope-part", key)
    if part is not None:
        return part["rows"]
    coefs = [genome.coef * m for m in multipliers]
    rows = []
    for slope in slopes:
        with Evaluator(engine, dataclasses.replace(cfg, world=dataclasses.replace(cfg.world, slope_deg=slope))) as ev:
            for m, r in zip(multipliers, coef_sweep(genome, ev, coefs)):
                rows.append(
                    {
                        "slope": slope,
                        "multiplier": m,
                        "coef": r["coef"],
                        "walker": r["walker"],
                        "standing": not r["fell"],
                        "fitness": r["fitness"],
                        "distance": r["distance"],
                    }
                )
    store.save_experiment("coef-slope-part", key, {"rows": rows})
    return rows


def fractions(rows: list[dict], multipliers=MULTIPLIERS) -> dict:
    """Per multiplier: the fractions of slopes walking and standing."""
    out = {}
    for m in multipliers:
        mine = [r for r in rows if r["multiplier"] == m]
        out[str(m)] = {
            "walking": float(np.mean([r["walker"] for r in mine])),
            "standing": float(np.mean([r["standing"] for r in mine])),
        }
    return out


def compare(per: list[dict], engines, multipliers=MULTIPLIERS) -> list[dict]:
    """Per raised multiplier and measure: Wilcoxon signed-rank against the evolved coef over
    the (champion, engine) pairs; with the means."""
    out = []
    base = str(multipliers[0])
    for m in multipliers[1:]:
        for measure in ("walking", "standing"):
            a = [c["fractions"][e][base][measure] for c in per for e in engines]
            b = [c["fractions"][e][str(m)][measure] for c in per for e in engines]
            stat, p = wilcoxon(b, a)
            out.append(
                {
                    "multiplier": m,
                    "measure": measure,
                    "pairs": len(a),
                    "test": "Wilcoxon signed-rank",
                    "statistic": stat,
                    "p": p,
                    "mean_evolved": float(np.mean(a)),
                    "mean_raised": float(np.mean(b)),
                    "better": int(sum(y > x for x, y in zip(a, b))),
                    "worse": int(sum(y < x for x, y in zip(a, b))),
                }
            )
    return out
