"""MuJoCo's sensor layout, named once: what one row of ``sensordata`` holds, in the order the
adapter (backends.mujoco) adds the sensors to the model: base position, base quaternion (w, x,
y, z), subtree centre of mass, joint angles, joint rates, then a position and a quaternion per
link of the robot's subtree."""

from __future__ import annotations

POS, QUAT, COM = slice(0, 3), slice(3, 7), slice(7, 10)
COM_Z = 9


def joint_slices(J: int) -> tuple[slice, slice, slice]:
    """The joint angles', joint rates' and link frames' columns for J actuated joints."""
    return slice(10, 10 + J), slice(10 + J, 10 + 2 * J), slice(10 + 2 * J, None)


def add_sensors(mujoco, spec, base: str, joints, links) -> None:
    """The sensors of the layout above, in its order (link frames as sensors: rollout records
    them in native code); frames are the body frames (mjOBJ_XBODY; mjOBJ_BODY is the principal
    inertia frame)."""
    S, O = mujoco.mjtSensor, mujoco.mjtObj
    rows = [(S.mjSENS_FRAMEPOS, O.mjOBJ_XBODY, base), (S.mjSENS_FRAMEQUAT, O.mjOBJ_XBODY, base)]
    rows += [(S.mjSENS_SUBTREECOM, O.mjOBJ_BODY, base)]
    rows += [(S.mjSENS_JOINTPOS, O.mjOBJ_JOINT, j) for j in joints] + [
        (S.mjSENS_JOINTVEL, O.mjOBJ_JOINT, j) for j in joints
    ]
    rows += [(kind, O.mjOBJ_XBODY, link) for link in links for kind in (S.mjSENS_FRAMEPOS, S.mjSENS_FRAMEQUAT)]
    for kind, objtype, name in rows:
        spec.add_sensor(type=kind, objtype=objtype, objname=name)
