"""The store read into plain records for reports/ (which runs no SQL and imports no engine)."""

from __future__ import annotations

import json
import platform
import time
from pathlib import Path

from .store import Store

EXPERIMENT_KINDS = (
    "strategies",
    "walkers",
    "census",
    "phase",
    "gait",
    "transfer",
    "conformance",
    "bench",
    "accuracy",
    "coef-sweep",
    "robustness",
)


def load_study(db: Path | str, run_ids=None) -> dict:
    """Runs (with histories and champion scores) and every stored experiment result."""
    study = {
        "provenance": {
            "generated": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
            "db": str(db),
            "machine": f"{platform.node()} ({platform.machine()}, {platform.system()} "
            f"{platform.release()}, Python {platform.python_version()})",
        },
        "runs": [],
        "experiments": {k: [] for k in EXPERIMENT_KINDS},
    }
    if not Path(db).exists():
        study["provenance"]["note"] = f"no store at {db}"
        return study
    with Store(db) as store:
        for r in store.runs():
            if run_ids and r["id"] not in run_ids:
                continue
            rec = store.run(r["id"])
            champion = None
            path = store.champion_path(rec["champion"])
            if path is not None and path.exists():
                champion = json.loads(path.read_text()).get("provenance", {}).get("scores")
            study["runs"].append(
                {
                    "id": rec["id"],
                    "created": rec["created"],
                    "status": rec["status"],
                    "backend": rec["backend"],
                    "engine_version": rec["engine_version"],
                    "seed": rec["seed"],
                    "strategy": rec["strategy"],
                    "world": rec["world"],
                    "git_commit": rec["git_commit"],
                    "config": rec["config"],
                    "history": store.history(rec["id"]),
                    "champion": str(path) if path else None,
                    "champion_scores": champion,
                }
            )
        for kind, config, result, created in store.conn.execute(
            "SELECT kind, config, result, created FROM experiments ORDER BY id"
        ).fetchall():
            study["experiments"].setdefault(kind, []).append(
                {"config": json.loads(config), "result": json.loads(result), "created": created}
            )
    engines = {}
    for r in study["runs"]:
        engines[r["backend"]] = r["engine_version"]
    study["provenance"]["engines"] = engines
    study["provenance"]["commits"] = sorted({r["git_commit"] for r in study["runs"]})
    return study
