"""The ctypes binding of the ODE shim (shim.c, built into ``_shim`` by setup.py): the model
struct mirrored field by field (its size checked against the built shim's), the functions'
signatures, the model checks' messages, and the abandon flag."""

from __future__ import annotations

import ctypes
import glob
from pathlib import Path

import numpy as np

from ..base import BackendUnavailable

HERE = Path(__file__).resolve().parent
INSTALL = (
    "ODE shim not built: apt-get install -y libode-dev, then reinstall gaitbench "
    "(pip install -e . builds backends/ode/_shim)"
)

D = ctypes.POINTER(ctypes.c_double)
I = ctypes.POINTER(ctypes.c_int)


class Model(ctypes.Structure):
    _fields_ = [
        ("nbody", ctypes.c_int),
        ("ngeom", ctypes.c_int),
        ("njoint", ctypes.c_int),
        ("nmotor", ctypes.c_int),
        ("body_mass", D),
        ("body_inertia", D),
        ("body_pos", D),
        ("body_quat", D),
        ("body_com_weight", D),
        ("nlink", ctypes.c_int),
        ("link_body", I),
        ("link_offset", D),
        ("link_quat", D),
        ("geom_body", I),
        ("geom_type", I),
        ("geom_size", D),
        ("geom_pos", D),
        ("geom_quat", D),
        ("joint_type", I),
        ("joint_parent", I),
        ("joint_child", I),
        ("joint_anchor", D),
        ("joint_axis", D),
        ("joint_lower", D),
        ("joint_upper", D),
        ("joint_effort", D),
        ("joint_limited", I),
        ("joint_motor", I),
        ("base_body", ctypes.c_int),
        ("dt", ctypes.c_double),
        ("friction", ctypes.c_double),
        ("kp", ctypes.c_double),
        ("kd", ctypes.c_double),
        ("substeps", ctypes.c_int),
        ("motor_gain", D),
        ("gravity", ctypes.c_double * 3),
        ("model", ctypes.c_int),
        ("fudge", ctypes.c_double),
        ("stop_erp", ctypes.c_double),
        ("weld_base", ctypes.c_int),
        ("bare", ctypes.c_int),
        ("terminate", ctypes.c_int),
        ("com_fraction", ctypes.c_double),
        ("cos_tilt", ctypes.c_double),
        ("abandon", ctypes.c_int),
    ]


class AbandonFlag:
    """The model's ``abandon`` field as an Event (set, clear, is_set): gb_rollout reads it
    before each episode while the GIL is released, so another thread can stop the batch."""

    def __init__(self, model: Model):
        self._model = model

    def set(self) -> None:
        self._model.abandon = 1

    def clear(self) -> None:
        self._model.abandon = 0

    def is_set(self) -> bool:
        return bool(self._model.abandon)


_LIB = None
CHECKS = {
    1: "more than 64 motors",
    2: "more than 256 bodies, joints or link frames",
    3: "base body out of range",
    4: "a geom on a body out of range",
    5: "a joint's parent or child body out of range",
    6: "a joint's motor index out of range",
    7: "motors not numbered 0..n-1 once each",
    8: "a geom of an unknown type",
    9: "a link frame on a body out of range",
}


def lib():
    global _LIB
    if _LIB is None:
        found = glob.glob(str(HERE / "_shim*.so"))
        if not found:
            raise BackendUnavailable(INSTALL)
        try:
            lib = ctypes.CDLL(found[0])
        except OSError as exc:
            raise BackendUnavailable(f"{INSTALL} ({exc})") from None
        lib.gb_init.restype = ctypes.c_int
        lib.gb_version.restype = ctypes.c_char_p
        lib.gb_rollout.restype = ctypes.c_int
        lib.gb_rollout.argtypes = [
            ctypes.POINTER(Model),
            ctypes.c_int,
            ctypes.c_int,
            D,
            D,
            D,
            D,
            D,
            I,
            D,
            D,
            I,
            D,
            D,
            D,
        ]
        lib.gb_begin.restype = ctypes.c_void_p
        lib.gb_begin.argtypes = [ctypes.POINTER(Model)]
        lib.gb_read.restype = ctypes.c_int
        lib.gb_read.argtypes = [ctypes.c_void_p, D, D, D, D, D, D, D]
        lib.gb_step.restype = ctypes.c_int
        lib.gb_last_error.restype = ctypes.c_char_p
        lib.gb_step.argtypes = [ctypes.c_void_p, D]
        lib.gb_step_force.restype = ctypes.c_int
        lib.gb_step_force.argtypes = [ctypes.c_void_p, D, D]
        lib.gb_read_many.restype = None
        lib.gb_read_many.argtypes = [ctypes.POINTER(ctypes.c_void_p), ctypes.c_int, D, D, D, D, D, D]
        lib.gb_step_many.restype = None
        lib.gb_step_many.argtypes = [ctypes.POINTER(ctypes.c_void_p), ctypes.c_int, D, D]
        lib.gb_pose.restype = None
        lib.gb_pose.argtypes = [ctypes.c_void_p, D, D]
        lib.gb_end.restype = None
        lib.gb_end.argtypes = [ctypes.c_void_p]
        lib.gb_info.restype = None
        lib.gb_info.argtypes = [ctypes.c_void_p, D, D, D, D, D, D]
        lib.gb_check.restype = ctypes.c_int
        lib.gb_check.argtypes = [ctypes.POINTER(Model)]
        lib.gb_model_size.restype = ctypes.c_size_t
        if lib.gb_model_size() != ctypes.sizeof(Model):  # the ctypes mirror must match the C struct
            raise BackendUnavailable(
                f"{INSTALL}: the built shim's model struct has {lib.gb_model_size()} bytes, "
                f"this adapter's {ctypes.sizeof(Model)}: rebuild it"
            )
        if lib.gb_init() != 1:
            raise BackendUnavailable("libode is not built with double precision (need dDOUBLE)")
        _LIB = lib
    return _LIB


def ptr(a: np.ndarray):
    return a.ctypes.data_as(I if a.dtype == np.int32 else D)
