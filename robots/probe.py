"""The contact probes: one box (0.2 x 0.2 x 0.1 m, 2 kg) that cannot tip over, for the
conformance contact checks (rest, sliding, static friction), and a tall one (0.05 x 0.2 x
0.2 m, 2 kg) that topples, for the landing check. A 10 g tab on a revolute joint inside
each gives the network a motor, so that it is a robot like any other."""
from __future__ import annotations

from pathlib import Path

SIZE = (0.2, 0.2, 0.1)
TALL = (0.05, 0.2, 0.2)  # x, y, z: tips about an edge parallel to y once tilted past atan(0.25) = 14 degrees
MASS = 2.0


def urdf_text(size: tuple = SIZE) -> str:
    sx, sy, sz = size
    ixx, iyy, izz = (MASS / 12 * (b * b + c * c) for b, c in ((sy, sz), (sx, sz), (sx, sy)))
    return f"""<?xml version="1.0"?>
<robot name="gaitbench_contact_probe">
  <link name="box">
    <inertial><mass value="{MASS}"/><inertia ixx="{ixx!r}" ixy="0" ixz="0" iyy="{iyy!r}" iyz="0" izz="{izz!r}"/></inertial>
    <collision><geometry><box size="{sx} {sy} {sz}"/></geometry></collision>
  </link>
  <link name="tab">
    <inertial><mass value="0.01"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
  </link>
  <joint name="tab_hinge" type="revolute"><parent link="box"/><child link="tab"/><axis xyz="0 1 0"/>
    <limit lower="-0.1" upper="0.1" effort="1" velocity="1"/></joint>
</robot>
"""


def write(folder: Path, size: tuple = SIZE) -> Path:
    path = Path(folder) / ("contact_probe.urdf" if size == SIZE else "contact_probe_%gx%gx%g.urdf" % size)
    path.write_text(urdf_text(size))
    return path
