"""Builds the ODE shim (backends/ode/shim.c) against the system libode found by pkg-config.

Everything else about the package is in pyproject.toml. Without libode-dev the
shim is skipped with a warning and the ODE backend reports how to install it.
"""

import shlex
import subprocess
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext


def pkg_config(*args):
    try:
        out = subprocess.run(["pkg-config", *args, "ode"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    return shlex.split(out)


class OptionalBuildExt(build_ext):
    def run(self):
        try:
            super().run()
        except Exception as exc:  # noqa: BLE001 - a missing libode must not break the install
            print(
                f"warning: ODE shim not built ({exc}); apt-get install -y libode-dev, then reinstall", file=sys.stderr
            )


cflags, libs = pkg_config("--cflags"), pkg_config("--libs")
ext = []
if libs is not None:
    precision = (pkg_config("--variable=precision") or [""])[0]
    define = [("dDOUBLE", None)] if precision == "dDOUBLE" else [("dSINGLE", None)]
    version = (pkg_config("--modversion") or ["unknown"])[0]
    define.append(("GB_ODE_VERSION", f'"{version}"'))
    ext.append(
        Extension(
            "backends.ode._shim",
            sources=["backends/ode/shim.c"],
            define_macros=define,
            extra_compile_args=["-O2", "-std=c99", *(cflags or [])],
            extra_link_args=libs,
        )
    )
else:
    print(
        "warning: pkg-config finds no ode; the ODE backend will be unavailable (apt-get install -y libode-dev)",
        file=sys.stderr,
    )

setup(ext_modules=ext, cmdclass={"build_ext": OptionalBuildExt})
