"""Figures as inline SVG strings (matplotlib, text kept as text). Inputs are plain records."""

from __future__ import annotations

import functools
import io
import re

import matplotlib as mpl
import numpy as np
from matplotlib.figure import Figure

from harness.core.stats import mean_band

# The figures' style, applied while each figure is drawn (no global matplotlib state is touched:
# figures are made with Figure, not pyplot, so no backend is chosen at import).
STYLE = {"svg.fonttype": "none", "font.size": 9, "axes.spines.top": False, "axes.spines.right": False}
COLORS = {"random": "#888888", "center-crossing": "#1f77b4", "cc-seeded": "#2ca02c", "adaptive": "#d62728"}


def _styled(draw):
    @functools.wraps(draw)
    def styled(*args, **kwargs):
        with mpl.rc_context(STYLE):
            return draw(*args, **kwargs)

    return styled


def _subplots(*args, figsize, **kwargs):
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(*args, **kwargs)


def _svg(fig) -> str:
    buf = io.StringIO()
    fig.savefig(buf, format="svg", bbox_inches="tight")
    text = buf.getvalue()
    text = re.sub(r"<metadata>.*?</metadata>", "", text[text.index("<svg") :], flags=re.S)  # RDF boilerplate
    return text


@_styled
def fitness_curves(groups: dict, title: str) -> str:
    """groups: strategy -> list of histories ([{generation, best, mean}]) of equal length."""
    fig, ax = _subplots(figsize=(6.4, 3.2))
    for strategy, histories in groups.items():
        n = min(len(h) for h in histories)
        gens = np.arange(n)
        c = COLORS.get(strategy, None)
        for key, style in (("best", "-"), ("mean", "--")):
            m, lo, hi = mean_band([[g[key] for g in h[:n]] for h in histories])
            ax.plot(gens, m, style, color=c, label=f"{strategy} {key} ({len(histories)} runs)")
            ax.fill_between(gens, lo, hi, color=c, alpha=0.15, lw=0)
    ax.set_xlabel("generation")
    ax.set_ylabel("fitness")
    ax.set_title(title)
    ax.legend(fontsize=7, frameon=False)
    return _svg(fig)


@_styled
def census_bars(rows: list, references: dict) -> str:
    fig, ax = _subplots(figsize=(6.4, 2.8))
    labels = [f"{r['mode']}\n{r['neurons']} neurons, n={r['n']}" for r in rows]
    x = np.arange(len(rows))
    for k, (key, off) in enumerate((("active", -0.2), ("periodic", 0.2))):
        f = np.array([r[f"{key}_fraction"] for r in rows]) * 100
        lo = f - np.array([r[f"{key}_ci95"][0] for r in rows]) * 100
        hi = np.array([r[f"{key}_ci95"][1] for r in rows]) * 100 - f
        ax.bar(x + off, f, 0.4, yerr=[lo, hi], label=key, color=["#1f77b4", "#ff7f0e"][k], capsize=3)
    for i, r in enumerate(rows):
        if r["mode"] in references:
            ax.plot([i - 0.45, i + 0.45], [references[r["mode"]]] * 2, "k:", lw=1.5)
    ax.set_xticks(x, labels, fontsize=7)
    ax.set_ylabel("% of circuits")
    ax.set_title("oscillation census (dotted: reference [3])")
    ax.legend(frameon=False)
    return _svg(fig)


@_styled
def phase_planes(result: dict) -> str:
    modes = list(result["modes"])
    fig, axes = _subplots(1, len(modes), figsize=(6.4, 3.0), sharex=True, sharey=True)
    i, j = result["neurons"]
    for ax, mode in zip(np.atleast_1d(axes), modes):
        for traj in result["modes"][mode]["trajectories"]:
            t = np.asarray(traj)
            ax.plot(t[:, 0], t[:, 1], lw=0.6)
            ax.plot(t[-1, 0], t[-1, 1], "k.", ms=3)
        frac = result["modes"][mode]["same_attractor_fraction"]
        ax.set_title(f"{mode}: {100 * frac:.0f} % same attractor", fontsize=8)
        ax.set_xlabel(f"output of neuron {i}")
    np.atleast_1d(axes)[0].set_ylabel(f"output of neuron {j}")
    return _svg(fig)


def _segments(parents: list, names: list):
    index = {n: k for k, n in enumerate(names)}
    return [(index[p], k) for k, p in enumerate(parents) if p in index]


@_styled
def filmstrip(gait: dict, frames: int = 10) -> str:
    poses = np.asarray(gait["poses"])  # (S, L, 2)
    step = gait["dt"] * gait["every"]
    span = gait["period"] or 2.0
    n = max(2, min(len(poses), int(round(span / step))))
    start = max(0, len(poses) // 2 - n // 2)
    picks = np.linspace(start, start + n - 1, frames).astype(int)
    segs = _segments(gait["link_parents"], gait["link_names"])
    fig, ax = _subplots(figsize=(6.4, 2.2))
    for k, f in enumerate(picks):
        p = poses[f].copy()
        p[:, 0] += k * 0.6 - p[0, 0]  # frames side by side
        for a, b in segs:
            side = gait["link_names"][b]
            ax.plot(p[[a, b], 0], p[[a, b], 1], "-", color="#d62728" if side.startswith("left") else "#1f77b4", lw=1.5)
        ax.text(p[0, 0], p[:, 1].max() + 0.08, f"{f * step:.2f} s", ha="center", fontsize=6)
    ax.axhline(0, color="k", lw=0.8)
    ax.set_aspect("equal")
    ax.axis("off")
    if gait.get("gait_class"):
        ax.set_title(f"{gait.get('backend', '')}: {gait['gait_class']}".lstrip(": "), fontsize=7)
    return _svg(fig)


@_styled
def output_traces(gait: dict) -> str:
    fig, ax = _subplots(figsize=(6.4, 2.2))
    step = gait["dt"] * gait["every"]
    for name, values in gait["output_traces"].items():
        t = np.arange(len(values)) * step
        ax.plot(t, values, "-" if "hip" in name else "--", lw=1, label=name)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("neuron output")
    ax.legend(fontsize=6, ncol=4, frameon=False)
    return _svg(fig)


@_styled
def heatmap(
    matrix: dict,
    engines: list,
    title: str,
    fmt: str = "{:.2f}",
    columns: list | None = None,
    xlabel: str = "walked on",
    vmin=None,
    vmax=None,
    notes: dict | None = None,
) -> str:
    """matrix[row][column]; rows ``engines`` (evolved on), columns ``columns`` (default the same);
    ``notes[row][column]``, when given, a second line of text in each cell (the gaits there)."""
    columns = engines if columns is None else columns
    m = np.array([[matrix[s][t] for t in columns] for s in engines], dtype=float)
    fig, ax = _subplots(figsize=(max(4.2, 1.0 + 0.9 * len(columns)), max(3.4, 1.2 + 0.45 * len(engines))))
    im = ax.imshow(m, cmap="viridis", vmin=vmin, vmax=vmax, aspect="auto")
    mid = ((m.max() if vmax is None else vmax) + (m.min() if vmin is None else vmin)) / 2
    for a in range(len(engines)):
        for b in range(len(columns)):
            text = fmt.format(m[a, b]) + (f"\n{notes[engines[a]][columns[b]]}" if notes else "")
            ax.text(
                b,
                a,
                text,
                ha="center",
                va="center",
                color="w" if m[a, b] < mid else "k",
                fontsize=8 if not notes else 6,
            )
    ax.set_xticks(range(len(columns)), columns, fontsize=7)
    ax.set_yticks(range(len(engines)), engines, fontsize=7)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("evolved on")
    ax.set_title(title)
    fig.colorbar(im, ax=ax, shrink=0.8)
    fig.tight_layout()
    return _svg(fig)


def walker_table(rows: list, judges: list) -> str:
    """The walker census as a heatmap: (evolved on, strategy) x (own engines, each judge, all four)."""
    cols = ["own"] + list(judges) + ["all four"]
    matrix, labels = {}, []
    for r in rows:
        label = (
            f"{r['cell']} / {r['strategy']}"
            + ("" if r.get("sensors", "none") == "none" else f" / {r['sensors']}")
            + "".join(f" / {x}" for x in r.get("settings", ()))
        )
        labels.append(label)
        matrix[label] = {
            "own": r["own"] / r["runs"],
            "all four": r["all"] / r["runs"],
            **{j: r["on"][j] / r["runs"] for j in judges},
        }
    return heatmap(matrix, labels, "fraction of runs whose champion is a walker", "{:.0%}", cols, "walker on", 0.0, 1.0)


@_styled
def robustness(result: dict) -> str:
    """One panel per perturbation: walking (solid, with a Wilson band) and standing (dotted)
    fractions against the level, one colour per engine."""
    names = list(dict.fromkeys(r["perturbation"] for r in result["rows"] if r["perturbation"] != "none"))
    engines = list(dict.fromkeys(r["backend"] for r in result["rows"]))
    cols = min(3, max(1, len(names)))
    nrows = -(-len(names) // cols)
    fig, axes = _subplots(nrows, cols, figsize=(3.2 * cols, 2.4 * nrows), squeeze=False)
    for ax, name in zip(axes.flat, names):
        for k, e in enumerate(engines):
            rows = sorted(
                (r for r in result["rows"] if r["backend"] == e and r["perturbation"] == name), key=lambda r: r["level"]
            )
            x = [r["level"] for r in rows]
            colour = f"C{k}"
            ax.plot(x, [r["walking"] for r in rows], "o-", color=colour, label=e, ms=3)
            ax.fill_between(
                x,
                [r["walking_ci"][0] for r in rows],
                [r["walking_ci"][1] for r in rows],
                color=colour,
                alpha=0.15,
                lw=0,
            )
            ax.plot(x, [r["standing"] for r in rows], ":", color=colour, lw=1)
        ax.set_title(name, fontsize=8)
        ax.set_ylim(-0.05, 1.05)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(names) :]:
        ax.axis("off")
    axes.flat[0].set_ylabel("fraction of trials")
    axes.flat[0].legend(fontsize=6, frameon=False)
    fig.tight_layout()
    return _svg(fig)


@_styled
def robustness_experiment(result: dict) -> str:
    """One panel per perturbation: each champion's standing area on each engine (a box per
    engine, the champions as points coloured by strategy): the engines as judges."""
    names, engines = result["perturbations"], result["engines"]
    fig, axes = _subplots(1, len(names), figsize=(3.2 * len(names), 2.6), squeeze=False)
    for ax, name in zip(axes.flat, names):
        data = [[c["areas"][e][name]["standing"] for c in result["champions"]] for e in engines]
        ax.boxplot(data, widths=0.5, showfliers=False)
        for k in range(len(engines)):
            for j, c in enumerate(result["champions"]):
                ax.plot(
                    k + 1 + 0.25 * (j / max(1, len(result["champions"]) - 1) - 0.5),
                    data[k][j],
                    "o",
                    ms=2.5,
                    color=COLORS.get(c["strategy"], "black"),
                    alpha=0.8,
                )
        ax.set_xticks(range(1, len(engines) + 1), engines, fontsize=7)
        ax.set_title(f"{name}: standing area", fontsize=8)
        ax.set_ylim(-0.05, 1.05)
    fig.tight_layout()
    return _svg(fig)


@_styled
def rhythm(sweeps: list) -> str:
    fig, (a, b) = _subplots(1, 2, figsize=(6.4, 2.6))
    for sw in sweeps:
        rows = sw["rows"]
        c = [r["coef"] for r in rows]
        a.plot(
            c,
            [np.nan if r["network_period"] is None else r["network_period"] for r in rows],
            "o-",
            label=f"{sw['backend']} network",
        )
        a.plot(c, [np.nan if r["period"] is None else r["period"] for r in rows], "x--", label=f"{sw['backend']} gait")
        b.plot(c, [r["speed"] for r in rows], "o-", label=sw["backend"])
    a.set_xlabel("coef")
    a.set_ylabel("period (s)")
    b.set_xlabel("coef")
    b.set_ylabel("speed (m/s)")
    a.legend(fontsize=6, frameon=False)
    return _svg(fig)


@_styled
def accuracy(result: dict) -> str:
    """Error against speed, log-log, one line per engine, each point labelled with its step."""
    fig, ax = _subplots(figsize=(6.4, 3.4))
    for engine in dict.fromkeys(r["backend"] for r in result["rows"]):
        rows = [r for r in result["rows"] if r["backend"] == engine and np.isfinite(r["error"]) and r["error"] > 0]
        ax.plot([r["steps_per_s"] for r in rows], [r["error"] for r in rows], "o-", label=engine)
        for r in rows:
            ax.annotate(
                f"{1000 * r['physics_dt']:g} ms",
                (r["steps_per_s"], r["error"]),
                fontsize=6,
                textcoords="offset points",
                xytext=(3, 3),
            )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("physics steps per second (one episode, one core)")
    ax.set_ylabel(f"RMS joint error (rad) vs {1000 * result['reference_dt']:g} ms")
    ax.legend(fontsize=7, frameon=False)
    return _svg(fig)
