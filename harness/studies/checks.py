"""One row of a conformance table: a measured value against a limit chosen from physics."""

from __future__ import annotations


def row(name: str, backend: str, value, limit, passed: bool | None = None, note: str = "") -> dict:
    """{name, backends, value, limit, passed[, note]}; passed is value <= limit unless given; a
    note says why a check could not measure (its value is then NaN and it fails)."""
    v = float(value)
    out = {
        "name": name,
        "backends": backend,
        "value": v,
        "limit": float(limit),
        "passed": bool(v <= limit) if passed is None else bool(passed),
    }
    if note:
        out["note"] = note
    return out
