"""The compiled kernel of the criterion's fast path (``criterion_kernel.c``), loaded with ctypes.

``tools/bootstrap.sh`` (``make venv``) compiles the C file into the venv as
``lib/cdpr_reconfig_ros/criterion_kernel-<CRC-32 of the source>.so``; a library built from another
version of the source is never loaded. Nothing compiles at run time: without the library (not
built, another prefix, a failed build) or with ``CDPR_RECONFIG_KERNEL=numpy`` the criterion runs
its numpy path, which gives the same answers (``test/test_criterion_paths.py``).
``CDPR_RECONFIG_KERNEL=compiled`` makes a missing library an error instead; another value is refused
(:class:`.errors.InputError` naming the variable: the CLI prints it, exit code 2).
"""

from __future__ import annotations

import ctypes
import os
import sys
import zlib
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from ..errors import InputError

SOURCE = Path(__file__).with_name("criterion_kernel.c")
ENV = "CDPR_RECONFIG_KERNEL"
CHOICES = ("auto", "compiled", "numpy")
CODE_EIGENVALUES, CODE_DEFER = -1, -2  # rows the numpy code decides: by eigenvalues, or all of it
PARAMETERS = 12  # force_min, force_max, f_ref, E*A, eigenvalue tolerance, Newton, load (3), centre of mass (3)


@dataclass(frozen=True)
class KernelRows:
    """The kernel's answer for N rows: tensions (N, m) [N], sym(K) (N, 6, 6) (zero where
    infeasible), code (N,) (a Classification value, CODE_EIGENVALUES or CODE_DEFER) and the
    batch's force scale [N] (``forces.distribute``)."""

    tensions: np.ndarray
    stiffness: np.ndarray
    code: np.ndarray
    scale: float


def library_path() -> Path:
    """Where ``tools/bootstrap.sh`` puts the library built from this version of the source."""
    digest = zlib.crc32(SOURCE.read_bytes())  # zlib, not hashlib: OpenSSL's import is 10 ms of start-up
    return Path(sys.prefix) / "lib" / "cdpr_reconfig_ros" / f"criterion_kernel-{digest:08x}.so"


@cache
def library() -> ctypes.CDLL | None:
    """The loaded kernel, or None for the numpy path (see the module docstring)."""
    choice = os.environ.get(ENV, "auto")
    if choice not in CHOICES:
        raise InputError(ENV, f"expected one of {', '.join(CHOICES)}, got {choice!r}")
    if choice == "numpy":
        return None
    try:  # an install without the C source (a wheel, colcon) has no library of it either
        path = library_path()
        lib = ctypes.CDLL(str(path))
        if lib.cdpr_kernel_parameters() != PARAMETERS:
            raise OSError(f"{path} expects {lib.cdpr_kernel_parameters()} parameters, not {PARAMETERS}")
    except OSError as exc:
        if choice == "compiled":
            raise InputError(ENV, f"compiled, but the kernel cannot be loaded ({exc}); run make venv") from exc
        return None
    c_long, c_void = ctypes.c_long, ctypes.c_void_p
    lib.cdpr_criterion.restype = ctypes.c_double
    args: list[type[ctypes.c_long | ctypes.c_void_p]] = [c_long, c_long]
    lib.cdpr_criterion.argtypes = args + [c_void, c_long] * 3 + [c_void, c_void, c_long] + [c_void] * 4
    return lib


def _rows(x, dtype, row_ndim: int) -> tuple[np.ndarray, int]:
    """A contiguous array of one row shared by all (row_ndim dimensions: stride 0) or of N rows,
    and its row stride in items."""
    x = np.ascontiguousarray(x, dtype=dtype)
    return x, 0 if x.ndim == row_ndim else x[0].size


def evaluate_rows(
    lib: ctypes.CDLL, robot, frame_anchors, platform_anchors, mask, positions, rotations, newton: bool
) -> KernelRows:
    """The kernel on N rows: anchors (N, m, 3) or (m, 3) [m], mask (N, m) or (m,) bool, positions
    (N, 3) [m], rotations (N, 3, 3) or (3, 3); ``newton``: the nearest-feasible tensions, else the closed form."""
    pos = np.ascontiguousarray(positions, dtype=float)
    n, m = pos.shape[0], np.shape(mask)[-1]
    a, a_stride = _rows(frame_anchors, float, 2)
    b, b_stride = _rows(platform_anchors, float, 2)
    present, mask_stride = _rows(mask, bool, 1)
    rot, rot_stride = _rows(rotations, float, 2)
    par = np.empty(PARAMETERS)
    par[:4] = robot.force_min, robot.force_max, robot.reference_tension, robot.axial_stiffness
    par[4:6] = robot.criterion.eigenvalue_tolerance, float(newton)
    par[6:9], par[9:12] = robot.gravity_wrench(), robot.center_of_mass
    tensions, sym, code = np.empty((n, m)), np.empty((n, 6, 6)), np.empty(n, np.int8)
    scale = lib.cdpr_criterion(
        n,
        m,
        a.ctypes.data,
        a_stride,
        b.ctypes.data,
        b_stride,
        present.ctypes.data,
        mask_stride,
        pos.ctypes.data,
        rot.ctypes.data,
        rot_stride,
        par.ctypes.data,
        tensions.ctypes.data,
        sym.ctypes.data,
        code.ctypes.data,
    )
    return KernelRows(tensions, sym, code, scale)
