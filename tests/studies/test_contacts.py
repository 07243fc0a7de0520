"""The landing check's rigid solution against closed forms (no engine)."""

import math

import numpy as np

from harness.studies.contacts import G, pivot_rotation
from robots import probe

W, _, H = probe.TALL
R, INERTIA = math.hypot(W, H) / 2, probe.MASS * (W * W + H * H) / 3  # about the edge
TIP = math.degrees(math.atan2(W, H))


def test_a_box_set_down_just_past_its_tipping_angle_falls_as_cosh():
    """No drop, no kick: phi'' = (m g r / I) sin(phi) ~ lambda^2 phi, so phi0 (cosh(lambda t) - 1)."""
    phi0 = 1e-4
    lam = math.sqrt(probe.MASS * G * R / INERTIA)
    for t in (0.1, 0.3, 0.5):
        turned = pivot_rotation(probe.TALL, probe.MASS, TIP + math.degrees(phi0), 0.0, t)
        np.testing.assert_allclose(turned, phi0 * (math.cosh(lam * t) - 1), rtol=1e-5)


def test_at_its_tipping_angle_the_landing_gives_no_kick():
    """On a slope of atan(w / h) the centre is over the edge and the momentum about the edge at
    touchdown is m v cos(s) (tan(s) h / 2 - w / 2) = 0: the box stays balanced."""
    assert abs(pivot_rotation(probe.TALL, probe.MASS, TIP, 1e-3, 0.5)) < 1e-9


def test_the_landing_kick_turns_it_further():
    """Past the tipping angle the touchdown's momentum about the edge adds rotation: 0.1 s after
    touching down from 1 mm the box has turned 31 % more than one set down still turns in 0.1 s
    (the check reads the kick's absence as -26 % of the dropped rotation)."""
    gap, s = 1e-3, math.radians(20.0)
    touchdown = math.sqrt(2 * gap / (G * math.cos(s)))
    still = pivot_rotation(probe.TALL, probe.MASS, 20.0, 0.0, 0.1)
    dropped = pivot_rotation(probe.TALL, probe.MASS, 20.0, gap, touchdown + 0.1)
    assert 1.25 < dropped / still < 1.4
