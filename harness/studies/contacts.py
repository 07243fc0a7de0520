"""Contact conformance checks, with tolerances from physics ("contacts that hold").

- rest: the probe box dropped 0.1 m onto the floor; penetration at rest and rebound.
- sliding: the box on a 30 degree slope with mu 0.3 (steeper than atan(mu) = 16.7
  degrees) slides with a = g (sin a - mu cos a) (Coulomb); its fitted acceleration.
- static friction: mu 1 holds any slope below 45 degrees, so nothing may slide: the box
  facing 10 degrees downhill and uphill, and the biped (floating base) standing with zero
  targets facing 10 degrees downhill (pelvis slide and the feet's creep over 2 s). The
  biped cannot stand facing uphill: its centre of mass (0.60 m up) projects 0.105 m
  behind the ankles, its heels reach 0.07 m, and the ankle range cannot lean it forward;
  every engine lets it tip over backwards, which is balance, not friction.
- landing: a tall box (``probe.TALL``) dropped from the start clearance onto a 20 degree
  slope with mu 1 lands flat, cannot stop dead (friction's moment would need the normal
  impulse 0.036 m ahead of its centre, outside the 0.025 m half-width), so it pivots about
  its downhill edge: the angular momentum about that edge is kept through the touchdown
  and then it falls as a rigid body hinged at the edge. Its rotation 0.1 s in against that
  solution. A heel strike is an event of this kind; Bullet's plane contact turned the box 61 % too
  far (its floor is now a box, as DART's).
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np

import backends
from backends.base import ActuatorSpec, WorldSpec
from robots import probe
from robots.biped import urdf_path

from ..core.sensors import pitch_of
from .checks import row

G = 9.81
# Rest: penetration of a resting 2 kg box. 1 mm: the clearance every engine starts the
# robot at; a rigid contact has none, a soft one (MuJoCo) a fraction of a millimetre.
REST_PENETRATION = 1e-3
# Rest: rebound above the floor after the drop. Restitution is 0 everywhere: 1 mm allows
# the contact's own separation noise, not a bounce.
REST_BOUNCE = 1e-3
# Sliding: relative error of the fitted acceleration against Coulomb's g (sin a - mu cos a).
# The law has no free parameter; 1 % allows the quadratic fit and soft-contact damping.
SLIDING_REL = 0.01
SLIDING_SLOPE, SLIDING_MU = 30.0, 0.3
# Static friction: displacement over 2 s at rest on a 10 degree slope with mu 1. 1 mm:
# contact and servo compliance; a sliding foot moves tens of millimetres.
STATIC_SLIDE = 1e-3
# Landing: relative error of the rotation at LANDING_T against the rigid pivot solution. The
# solution moves 4.3 % per 2 ms that the pivot starts early or late; a soft contact spreads the
# touchdown over its time constant (MuJoCo's: 4 ms, up to 8.6 %): 10 %. No kick at touchdown
# would read -26 %.
LANDING_REL = 0.10
LANDING_SLOPE, LANDING_T = 20.0, 0.1


def _box_rollout(engine, box: Path, world: WorldSpec, steps: int):
    """The probe with its tab unactuated: the default spring (200 N m / rad) on the tab's
    1e-6 kg m^2 is far past the explicit law's stability bound (conformance 'servo'), so it
    would bang between its stops every step and shake the box by however stiff they are."""
    sim = backends.get(engine).load(box, world, ActuatorSpec(kp=0.0, kd=0.0), threads=1)
    try:
        return sim.rollout(np.zeros((1, steps, 1)))
    finally:
        sim.close()


def rest(engines, box: Path) -> list[dict]:
    rows = []
    for e in engines:
        tr = _box_rollout(e, box, WorldSpec(world="3d", drop=0.1), 150)
        bottom = tr.base_pos[0, :, 2] - probe.SIZE[2] / 2
        landed = int(np.argmax(bottom < 2e-3))
        rows.append(
            row("rest: box dropped 0.1 m, penetration at rest (m)", e, max(0.0, -bottom[-20:].min()), REST_PENETRATION)
        )
        rows.append(row("rest: box dropped 0.1 m, rebound (m)", e, max(0.0, bottom[landed:].max()), REST_BOUNCE))
    return rows


def sliding(engines, box: Path) -> list[dict]:
    a = math.radians(SLIDING_SLOPE)
    expected = -G * (math.sin(a) - SLIDING_MU * math.cos(a))  # downhill is -x
    rows = []
    for e in engines:
        tr = _box_rollout(e, box, WorldSpec(world="3d", slope_deg=SLIDING_SLOPE, friction=SLIDING_MU), 150)
        t = np.arange(tr.steps + 1) * tr.dt
        late = t >= 0.5  # after the drop onto the slope has settled
        fitted = 2 * np.polyfit(t[late], tr.base_pos[0, late, 0], 2)[0]
        rows.append(
            row(
                f"sliding: box on {SLIDING_SLOPE:g} deg, mu {SLIDING_MU:g}, |a - g(sin - mu cos)| / |a|",
                e,
                abs(fitted - expected) / abs(expected),
                SLIDING_REL,
            )
        )
    return rows


def static_friction(engines, box: Path) -> list[dict]:
    rows = []
    for e in engines:
        for slope in (-10.0, 10.0):
            tr = _box_rollout(e, box, WorldSpec(world="3d", slope_deg=slope), 200)
            rows.append(
                row(
                    f"static friction: box facing {slope:+g} deg, mu 1, slide in 2 s (m)",
                    e,
                    abs(tr.base_pos[0, -1, 0] - tr.base_pos[0, 0, 0]),
                    STATIC_SLIDE,
                )
            )
        sim = backends.get(e).load(urdf_path("3d"), WorldSpec(world="3d", slope_deg=-10.0), ActuatorSpec(), threads=1)
        try:
            tr = sim.rollout(np.zeros((1, 200, len(sim.joint_names))), record_links=True)
        finally:
            sim.close()
        names = list(tr.link_names)
        feet = [i for i, n in enumerate(names) if "foot" in n]
        creep = max(abs(tr.link_pos[0, -1, f, 0] - tr.link_pos[0, 0, f, 0]) for f in feet)
        rows.append(
            row(
                "static friction: biped facing -10 deg, mu 1, pelvis slide in 2 s (m)",
                e,
                abs(tr.base_pos[0, -1, 0] - tr.base_pos[0, 0, 0]),
                STATIC_SLIDE,
            )
        )
        rows.append(row("static friction: biped facing -10 deg, mu 1, feet creep in 2 s (m)", e, creep, STATIC_SLIDE))
    return rows


def pivot_rotation(size: tuple, mass: float, slope_deg: float, gap: float, t_end: float) -> float:
    """The rigid solution of the landing check (rad turned by ``t_end``): a box of ``size``
    (x, y, z) standing on a slope, starting ``gap`` above it, falls along the tilted gravity,
    lands flat, keeps its angular momentum about the downhill edge through the touchdown and
    then pivots there: I phi'' = m g r sin(phi), phi the edge-to-centre line from vertical."""
    w, _, z = size
    s = math.radians(slope_deg)
    r, inertia = math.hypot(w, z) / 2, mass * (w * w + z * z) / 3
    touchdown = math.sqrt(2 * gap / (G * math.cos(s)))
    v = G * touchdown
    omega = mass * v * (math.sin(s) * z / 2 - math.cos(s) * w / 2) / inertia
    phi0 = s - math.atan2(w, z)
    k = mass * G * r / inertia
    from scipy import integrate  # here: at import it costs every command ~0.5 s

    sol = integrate.solve_ivp(
        lambda _, y: (y[1], k * math.sin(y[0])), (touchdown, t_end), (phi0, omega), rtol=1e-10, atol=1e-12
    )
    return float(sol.y[0, -1] - phi0)


def landing(engines, tall: Path) -> list[dict]:
    world = WorldSpec(world="3d", slope_deg=LANDING_SLOPE, dt=1e-3, substeps=1)  # the default 1 ms physics step
    steps = int(round(LANDING_T / world.dt))
    rows = []
    for e in engines:
        tr = _box_rollout(e, tall, world, steps)
        turned = abs(float(pitch_of(tr.base_quat[0, -1])))  # the edge is along y
        expected = pivot_rotation(
            probe.TALL, probe.MASS, LANDING_SLOPE, tr.base_pos[0, 0, 2] - probe.TALL[2] / 2, LANDING_T
        )
        rows.append(
            row(
                f"landing: tall box onto {LANDING_SLOPE:g} deg, mu 1, rotation at {LANDING_T:g} s "
                f"against the rigid pivot, |err| / rigid",
                e,
                abs(turned - expected) / expected,
                LANDING_REL,
            )
        )
    return rows


def checks(engines, names) -> list[dict]:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        box = probe.write(Path(tmp))
        if "rest" in names:
            rows += rest(engines, box)
        if "sliding" in names:
            rows += sliding(engines, box)
        if "static-friction" in names:
            rows += static_friction(engines, box)
        if "landing" in names:
            rows += landing(engines, probe.write(Path(tmp), probe.TALL))
    return rows
