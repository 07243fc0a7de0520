"""One row of a conformance table: a measured value against a limit chosen from physics."""
from __future__ import annotations


def row(name: str, backend: str, value, limit, passed: bool | None = None) -> dict:
    """{name, backends, value, limit, passed}; passed is value <= limit unless given."""
    v = float(value)
    return {"name": name, "backends": backend, "value": v, "limit": float(limit),
            "passed": bool(v <= limit) if passed is None else bool(passed)}
