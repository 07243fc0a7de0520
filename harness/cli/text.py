"""What the run commands print: a champion's line, a run's summary."""

from __future__ import annotations

from pathlib import Path


def champion_line(c: dict, name: str = "champion") -> str:
    verdict = "WALKER" if c["walker"] else "not a walker: " + ", ".join(c["walker_failures"])
    verdict += f" (rule {c['walker_rule']}); gait: {c['gait_class']}" if "gait_class" in c else ""
    slip = "/".join("-" if v is None else f"{v:.2f}" for v in c["stance_slip"])
    return (
        f"{name}: fitness {c['fitness']:.3f}, {c['distance']:.2f} m, fell={c['fell']}, hip sign changes "
        f"{c['hip_sign_changes']}, steps {'/'.join(map(str, c['steps']))}, stance slip {slip} m/s, "
        f"height error {c['height_error']:.3f} m -> {verdict}"
    )


def summary_text(s) -> str:
    c = s.champion_scores
    if "engines" in c:
        head = [f"champion: combined ({c['combine']}) fitness {c['fitness']:.3f}, walker on all: {c['walker']}"]
        where = lambda e: f"  on {e['backend']}" + (f" (condition {e['condition']})" if e["condition"] else "")  # noqa: E731
        rows = [champion_line(e, where(e)) for e in c["engines"]]
    else:
        head, rows = [], [champion_line(c)]
    run = (
        f"run {s.run_id} ({s.backend} {s.engine_version}, {s.strategy}, {s.world}, seed {s.seed}): best evolved "
        f"fitness {max(h['best'] for h in s.history):.3f} in {len(s.history)} generations, {s.seconds:.1f} s, "
        f"{s.evaluations_per_second:.0f} evaluations/s"
    )
    k = s.cost
    spent = (
        [
            f"cost: {k['core_s']:.0f} core-seconds (evaluation {k['evaluation']['wall_s']:.1f} s on "
            f"{k['evaluation'].get('cores', k['cores'])} cores, selection {k['selection']['wall_s']:.1f} s on "
            f"{k['selection'].get('cores', k['cores'])}), {k['cpu_s']:.0f} CPU-seconds"
        ]
        if k
        else []
    )
    where = [f"results: {Path(s.db).resolve()}", f"champion: {Path(s.champion).resolve()}"]
    return "\n".join([run, *head, *rows, *spent, *where])
