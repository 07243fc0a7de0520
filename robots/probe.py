"""The contact probes: one box (0.2 x 0.2 x 0.1 m, 2 kg) that cannot tip over, for the
conformance contact checks (rest, sliding, static friction), and a tall one (0.05 x 0.2 x
0.2 m, 2 kg) that topples, for the landing check. A 10 g tab on a revolute joint inside
each gives the network a motor, so that it is a robot like any other. And a pendulum (a
0.4 m, 1 kg rod hinged to a welded base) that swings from horizontal into a joint stop, for
the stop-impact check."""

from __future__ import annotations

from pathlib import Path

from .biped import box_inertia

SIZE = (0.2, 0.2, 0.1)
TALL = (0.05, 0.2, 0.2)  # x, y, z: tips about an edge parallel to y once tilted past atan(0.25) = 14 degrees
MASS = 2.0


def _box(mass: float, size: tuple, at: str = "") -> str:
    """A solid box's inertial and collision elements, centred at ``at`` (an origin element)."""
    sx, sy, sz = size
    ixx, iyy, izz = box_inertia(mass, size)
    return (
        f'<inertial>{at}<mass value="{mass}"/><inertia ixx="{ixx!r}" ixy="0" ixz="0" iyy="{iyy!r}" iyz="0" '
        f'izz="{izz!r}"/></inertial>\n'
        f'    <collision>{at}<geometry><box size="{sx} {sy} {sz}"/></geometry></collision>'
    )


def urdf_text(size: tuple = SIZE) -> str:
    return f"""<?xml version="1.0"?>
<robot name="gaitbench_contact_probe">
  <link name="box">
    {_box(MASS, size)}
  </link>
  <link name="tab">
    <inertial><mass value="0.01"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
  </link>
  <joint name="tab_hinge" type="revolute"><parent link="box"/><child link="tab"/><axis xyz="0 1 0"/>
    <limit lower="-0.1" upper="0.1" effort="1" velocity="1"/></joint>
</robot>
"""


def write(folder: Path, size: tuple = SIZE) -> Path:
    path = Path(folder) / ("contact_probe.urdf" if size == SIZE else "contact_probe_{:g}x{:g}x{:g}.urdf".format(*size))
    path.write_text(urdf_text(size))
    return path


ROD = (0.04, 0.04, 0.4)  # x, y, z (m): hangs along -z from the hinge at the base's centre
ROD_MASS = 1.0
STOP = 0.3  # rad: the hinge's lower limit, short of hanging straight down (0), so gravity holds it there
START = 1.5707963267948966  # rad: horizontal, at rest


def pendulum_text() -> str:
    return f"""<?xml version="1.0"?>
<robot name="gaitbench_stop_probe">
  <link name="base">
    {_box(1.0, (0.1, 0.1, 0.1))}
  </link>
  <link name="rod">
    {_box(ROD_MASS, ROD, f'<origin xyz="0 0 {-ROD[2] / 2}"/>')}
  </link>
  <joint name="hinge" type="revolute"><parent link="base"/><child link="rod"/><axis xyz="0 1 0"/>
    <limit lower="{STOP}" upper="2.0" effort="1" velocity="100"/></joint>
</robot>
"""


def write_pendulum(folder: Path) -> Path:
    path = Path(folder) / "stop_probe.urdf"
    path.write_text(pendulum_text())
    return path
