"""Physics backends behind one protocol (backends.base), and the registry of engines.

base: the protocol and its types; common: the robot loader, the servo law, command
checks, divergence limits, quaternions; stepped: the episode loop of engines stepped
from Python; parallel: worker processes; mujoco, bullet, dart, ode: one adapter each
(ode/ holds the C shim).
"""

from __future__ import annotations

from .base import ActuatorSpec, Backend, BackendError, BackendUnavailable, Simulation, Trajectory, WorldSpec


def _mujoco():
    from .mujoco import MujocoBackend

    return MujocoBackend()


def _ode():
    from .ode import OdeBackend

    return OdeBackend()


def _bullet():
    from .bullet import BulletBackend

    return BulletBackend()


def _dart():
    from .dart import DartBackend

    return DartBackend()


REGISTRY = {"mujoco": _mujoco, "bullet": _bullet, "dart": _dart, "ode": _ode}


def known() -> tuple:
    return tuple(REGISTRY)


def get(name: str) -> Backend:
    """The backend called ``name``; a clear error for an unknown one."""
    try:
        factory = REGISTRY[name]
    except KeyError:
        raise BackendError(f"unknown backend {name!r}; known: {', '.join(known())}") from None
    return factory()


def available() -> list[dict]:
    """Each engine, whether it can be used here, and its version or install hint."""
    rows = []
    for name in known():
        backend = get(name)
        try:
            rows.append({"name": name, "available": True, "version": backend.version()})
        except BackendUnavailable as exc:
            rows.append({"name": name, "available": False, "version": None, "hint": str(exc)})
    return rows


__all__ = [
    "ActuatorSpec",
    "Backend",
    "BackendError",
    "BackendUnavailable",
    "Simulation",
    "Trajectory",
    "WorldSpec",
    "get",
    "known",
    "available",
]
