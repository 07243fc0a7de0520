"""The results store: one SQLite file.

Tables: ``runs`` (full resolved config, engine and version, seed, git commit, the
GA state after the last finished generation), ``generations`` (best, mean, std,
walkers, diverged, seconds per generation), ``individuals`` (genes as float64
bytes, fitness and its terms) and, for runs over several engines or conditions,
``engine_scores`` (each individual's score on each engine and condition), ``selection_walks``
(the candidates walked to choose a champion on other engines, harness.run.select). Each
generation is one transaction: a killed run loses at most the generation in progress, and
resumes from the stored GA state.
"""

from __future__ import annotations

import json
import os
import sqlite3
import time
from contextlib import closing
from pathlib import Path

import numpy as np

DEFAULT_DB = Path("results") / "gaitbench.sqlite"
SCHEMA_VERSION = 1

SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    created TEXT NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('running', 'finished')),
    backend TEXT NOT NULL,
    engine_version TEXT NOT NULL,
    seed INTEGER NOT NULL,
    strategy TEXT NOT NULL,
    world TEXT NOT NULL,
    git_commit TEXT NOT NULL,
    config TEXT NOT NULL,
    ga_state TEXT,
    champion TEXT
);
CREATE TABLE IF NOT EXISTS run_meta (  -- what a resume checks besides the config (robot file digest)
    run_id INTEGER NOT NULL REFERENCES runs(id),
    key TEXT NOT NULL, value TEXT NOT NULL,
    PRIMARY KEY (run_id, key)
);
CREATE TABLE IF NOT EXISTS generations (
    run_id INTEGER NOT NULL REFERENCES runs(id),
    generation INTEGER NOT NULL,
    best REAL NOT NULL, mean REAL NOT NULL, std REAL NOT NULL,
    walkers INTEGER NOT NULL, diverged INTEGER NOT NULL, seconds REAL NOT NULL,
    PRIMARY KEY (run_id, generation)
);
CREATE TABLE IF NOT EXISTS experiments (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    kind TEXT NOT NULL,
    created TEXT NOT NULL,
    config TEXT NOT NULL,
    result TEXT NOT NULL,
    UNIQUE (kind, config)
);
CREATE TABLE IF NOT EXISTS individuals (
    run_id INTEGER NOT NULL REFERENCES runs(id),
    generation INTEGER NOT NULL,
    idx INTEGER NOT NULL,
    genes BLOB NOT NULL,
    fitness REAL NOT NULL, distance REAL NOT NULL,
    fell INTEGER NOT NULL, diverged INTEGER NOT NULL, walker INTEGER NOT NULL,
    status TEXT NOT NULL,
    PRIMARY KEY (run_id, generation, idx)
);
CREATE TABLE IF NOT EXISTS engine_scores (
    run_id INTEGER NOT NULL REFERENCES runs(id),
    generation INTEGER NOT NULL,
    idx INTEGER NOT NULL,
    backend TEXT NOT NULL,
    condition INTEGER NOT NULL,
    fitness REAL NOT NULL, distance REAL NOT NULL, fell INTEGER NOT NULL, walker INTEGER NOT NULL,
    PRIMARY KEY (run_id, generation, idx, backend, condition)
);
CREATE TABLE IF NOT EXISTS selection_walks (
    run_id INTEGER NOT NULL REFERENCES runs(id),
    engines TEXT NOT NULL,  -- the engines selected on, 'a,b'
    generation INTEGER NOT NULL,
    idx INTEGER NOT NULL,
    backend TEXT NOT NULL,
    fitness REAL NOT NULL, distance REAL NOT NULL, fell INTEGER NOT NULL, walker INTEGER NOT NULL,
    hip_sign_changes INTEGER NOT NULL, max_tilt REAL NOT NULL,
    PRIMARY KEY (run_id, engines, generation, idx, backend)
);
"""


class StoreError(Exception):
    pass


class Store:
    def __init__(self, path: Path | str = DEFAULT_DB, create: bool = True):
        """``create=False``: the store must exist (resume, listing): a missing one is an error,
        not a new empty file."""
        self.path = Path(path)
        if not create and not self.path.exists():
            raise StoreError(f"{self.path}: no such store")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise StoreError(f"{self.path}: cannot create its folder ({exc.strerror or exc})") from None
        if self.path.is_dir():
            raise StoreError(f"{self.path}: is a directory, expected a store file")
        writable = os.access(self.path, os.W_OK) if self.path.exists() else os.access(self.path.parent, os.W_OK)
        if not writable:
            raise StoreError(f"{self.path}: not writable (a store is written as runs go)")
        try:
            self.conn = sqlite3.connect(self.path, timeout=60.0)
            self.conn.execute("PRAGMA journal_mode=WAL")  # readers never block the writer
            fresh = self.conn.execute("SELECT name FROM sqlite_master WHERE name = 'experiments'").fetchone() is None
            self.conn.executescript(SCHEMA)  # idempotent: adds tables a store made by an older version lacks
            if fresh:
                with self.conn:
                    self.conn.execute("INSERT OR IGNORE INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
        except sqlite3.DatabaseError as exc:
            raise StoreError(f"{self.path}: not a gaitbench SQLite store ({exc})") from None

    def close(self):
        self.conn.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def next_run_id(self) -> int:
        """The id the next created run gets (AUTOINCREMENT: never one a deleted run had)."""
        row = self.conn.execute("SELECT seq FROM sqlite_sequence WHERE name = 'runs'").fetchone()
        return (row[0] if row else 0) + 1

    def create_run(
        self, *, backend, engine_version, seed, strategy, world, git_commit, config: dict, meta: dict | None = None
    ) -> int:
        with self.conn:
            cur = self.conn.execute(
                "INSERT INTO runs (created, status, backend, engine_version, seed, strategy, world, git_commit, config)"
                " VALUES (?, 'running', ?, ?, ?, ?, ?, ?, ?)",
                (
                    time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                    backend,
                    engine_version,
                    seed,
                    strategy,
                    world,
                    git_commit,
                    json.dumps(config),
                ),
            )
            self.conn.executemany(
                "INSERT INTO run_meta VALUES (?, ?, ?)", [(cur.lastrowid, k, str(v)) for k, v in (meta or {}).items()]
            )
        return int(cur.lastrowid)

    def run_meta(self, run_id: int) -> dict:
        return dict(self.conn.execute("SELECT key, value FROM run_meta WHERE run_id = ?", (run_id,)).fetchall())

    def set_run_meta(self, run_id: int, values: dict) -> None:
        """Set (or replace) some of the run's ``run_meta`` keys, in one transaction."""
        with self.conn:
            self.conn.executemany(
                "INSERT OR REPLACE INTO run_meta VALUES (?, ?, ?)", [(run_id, k, str(v)) for k, v in values.items()]
            )

    def commit_generation(
        self, run_id: int, generation: int, genes: np.ndarray, scores, ga_state: dict, seconds: float
    ) -> None:
        """Write one generation (summary, individuals, GA state after tell) atomically."""
        f = scores.fitness
        rows = [
            (
                run_id,
                generation,
                i,
                np.asarray(genes[i], dtype="<f8").tobytes(),
                float(f[i]),
                float(scores.distance[i]),
                int(scores.fell[i]),
                int(scores.diverged[i]),
                int(scores.walker[i]),
                scores.reasons[i] or "ok",
            )
            for i in range(len(f))
        ]
        try:
            self._commit_generation(run_id, generation, genes, scores, ga_state, seconds, rows, f)
        except sqlite3.IntegrityError:
            raise StoreError(
                f"{self.path}: run {run_id} already has generation {generation}: is it being "
                "resumed elsewhere at the same time?"
            ) from None

    def _commit_generation(self, run_id, generation, genes, scores, ga_state, seconds, rows, f) -> None:
        with self.conn:
            self.conn.execute(
                "INSERT INTO generations VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    run_id,
                    generation,
                    float(f.max()),
                    float(f.mean()),
                    float(f.std()),
                    int(scores.walker.sum()),
                    int(scores.diverged.sum()),
                    float(seconds),
                ),
            )
            self.conn.executemany("INSERT INTO individuals VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", rows)
            for backend, condition, part in getattr(scores, "parts", ()):
                self.conn.executemany(
                    "INSERT INTO engine_scores VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                    [
                        (
                            run_id,
                            generation,
                            i,
                            backend,
                            condition,
                            float(part.fitness[i]),
                            float(part.distance[i]),
                            int(part.fell[i]),
                            int(part.walker[i]),
                        )
                        for i in range(len(f))
                    ],
                )
            self.conn.execute("UPDATE runs SET ga_state = ? WHERE id = ?", (json.dumps(ga_state), run_id))

    def finish_run(self, run_id: int, champion: str) -> None:
        """The champion's path is stored relative to the store's folder (``champion_path``
        resolves it), so a store and its results can move together."""
        rel = os.path.relpath(Path(champion).resolve(), self.path.resolve().parent)
        with self.conn:
            self.conn.execute("UPDATE runs SET status = 'finished', champion = ? WHERE id = ?", (rel, run_id))

    def champion_path(self, stored: str | None) -> Path | None:
        """A stored champion path, resolved against the store's folder (absolute paths as they are)."""
        return None if not stored else (self.path.resolve().parent / stored)

    def run(self, run_id: int) -> dict:
        with closing(self.conn.execute("SELECT * FROM runs WHERE id = ?", (run_id,))) as cur:
            row = cur.fetchone()
            if row is None:
                raise StoreError(f"{self.path}: no run with id {run_id}")
            names = [d[0] for d in cur.description]
        rec = dict(zip(names, row))
        rec["config"] = json.loads(rec["config"])
        rec["ga_state"] = json.loads(rec["ga_state"]) if rec["ga_state"] else None
        return rec

    def find_run(self, config: dict, resolve=None) -> dict | None:
        """The newest run with this resolved configuration, as {id, status}. ``resolve`` maps a
        stored configuration to its resolved form (a store written before a field was added
        holds configurations without it); a stored one that cannot be resolved is skipped."""
        want = json.dumps(config, sort_keys=True)
        for rid, status, stored in self.conn.execute("SELECT id, status, config FROM runs ORDER BY id DESC"):
            cfg = json.loads(stored)
            if resolve is not None:
                try:
                    cfg = resolve(cfg)
                except Exception:  # a configuration this version cannot read is not this one
                    continue
            if json.dumps(cfg, sort_keys=True) == want:
                return {"id": rid, "status": status}
        return None

    def experiment(self, kind: str, config: dict) -> dict | None:
        """The stored result of an experiment with exactly this configuration, if any."""
        row = self.conn.execute(
            "SELECT result FROM experiments WHERE kind = ? AND config = ?", (kind, json.dumps(config, sort_keys=True))
        ).fetchone()
        return None if row is None else json.loads(row[0])

    def save_experiment(self, kind: str, config: dict, result: dict) -> None:
        with self.conn:
            self.conn.execute(
                "INSERT OR REPLACE INTO experiments (kind, created, config, result) VALUES (?, ?, ?, ?)",
                (kind, time.strftime("%Y-%m-%dT%H:%M:%S%z"), json.dumps(config, sort_keys=True), json.dumps(result)),
            )

    def experiments(self, kind: str) -> list[tuple[dict, dict]]:
        """Every stored (config, result) of ``kind``, oldest first."""
        rows = self.conn.execute(
            "SELECT config, result FROM experiments WHERE kind = ? ORDER BY id", (kind,)
        ).fetchall()
        return [(json.loads(c), json.loads(r)) for c, r in rows]

    def runs(self) -> list[dict]:
        cur = self.conn.execute(
            "SELECT r.id, r.created, r.status, r.backend, r.strategy, r.world, r.seed, "
            "(SELECT COUNT(*) FROM generations g WHERE g.run_id = r.id), "
            "(SELECT MAX(best) FROM generations g WHERE g.run_id = r.id) FROM runs r ORDER BY r.id"
        )
        keys = ("id", "created", "status", "backend", "strategy", "world", "seed", "generations", "best")
        return [dict(zip(keys, row)) for row in cur.fetchall()]

    def history(self, run_id: int) -> list[dict]:
        cur = self.conn.execute(
            "SELECT generation, best, mean, std, walkers, diverged, seconds FROM generations WHERE run_id = ? "
            "ORDER BY generation",
            (run_id,),
        )
        keys = ("generation", "best", "mean", "std", "walkers", "diverged", "seconds")
        return [dict(zip(keys, row)) for row in cur.fetchall()]

    def genes(self, run_id: int, generation: int) -> np.ndarray:
        """(population, genes) of one stored generation, in index order."""
        rows = self.conn.execute(
            "SELECT genes FROM individuals WHERE run_id = ? AND generation = ? ORDER BY idx", (run_id, generation)
        ).fetchall()
        return np.array([np.frombuffer(r[0], dtype="<f8") for r in rows])

    def engine_scores(self, run_id: int, generation: int) -> list[dict]:
        """Each individual's score on each engine and condition of one generation."""
        cur = self.conn.execute(
            "SELECT idx, backend, condition, fitness, distance, fell, walker FROM engine_scores "
            "WHERE run_id = ? AND generation = ? ORDER BY idx, backend, condition",
            (run_id, generation),
        )
        keys = ("idx", "backend", "condition", "fitness", "distance", "fell", "walker")
        return [dict(zip(keys, row)) for row in cur.fetchall()]

    def generation_bests(self, run_id: int) -> list[dict]:
        """Each stored generation's highest-fitness individual (lowest index on ties), by generation."""
        rows = self.conn.execute(
            "SELECT generation, idx, genes, fitness FROM (SELECT generation, idx, genes, fitness, ROW_NUMBER() "
            "OVER (PARTITION BY generation ORDER BY fitness DESC, idx ASC) AS rank FROM individuals "
            "WHERE run_id = ?) WHERE rank = 1 ORDER BY generation",
            (run_id,),
        ).fetchall()
        return [
            {"generation": g, "idx": i, "genes": np.frombuffer(b, dtype="<f8").copy(), "fitness": f}
            for g, i, b, f in rows
        ]

    def save_selection(self, run_id: int, engines: str, pool: list, parts: list) -> None:
        """One transaction: each candidate's (``pool``: dicts of generation, idx) walk on each
        engine (``parts``: [(engine, condition, Scores)]) of a selection on ``engines``."""
        rows = [
            (
                run_id,
                engines,
                c["generation"],
                c["idx"],
                e,
                float(s.fitness[i]),
                float(s.distance[i]),
                int(s.fell[i]),
                int(s.walker[i]),
                int(s.hip_sign_changes[i]),
                float(s.max_tilt[i]),
            )
            for e, _, s in parts
            for i, c in enumerate(pool)
        ]
        with self.conn:
            self.conn.executemany("INSERT OR REPLACE INTO selection_walks VALUES (?,?,?,?,?,?,?,?,?,?,?)", rows)

    def selection_walks(self, run_id: int, engines: str) -> list[dict]:
        keys = ("generation", "idx", "backend", "fitness", "distance", "fell", "walker", "hip_sign_changes", "max_tilt")
        cur = self.conn.execute(
            f"SELECT {', '.join(keys)} FROM selection_walks WHERE run_id = ? AND engines = ? "
            "ORDER BY generation, idx, backend",
            (run_id, engines),
        )
        return [dict(zip(keys, row)) for row in cur.fetchall()]

    _INDIVIDUAL = ("generation", "idx", "genes", "fitness", "distance", "fell", "diverged", "walker", "status")

    def _individual(self, where: str, args: tuple) -> dict | None:
        row = self.conn.execute(
            f"SELECT {', '.join(self._INDIVIDUAL)} FROM individuals WHERE {where} LIMIT 1", args
        ).fetchone()
        if row is None:
            return None
        rec = dict(zip(self._INDIVIDUAL, row))
        rec["genes"] = np.frombuffer(rec["genes"], dtype="<f8").copy()
        return rec

    def individual(self, run_id: int, generation: int, idx: int) -> dict:
        rec = self._individual("run_id = ? AND generation = ? AND idx = ?", (run_id, generation, idx))
        if rec is None:
            raise StoreError(f"{self.path}: run {run_id} has no individual {idx} in generation {generation}")
        return rec
