"""The C++ physics core (build/libepdcore.so) for the Python tools, through ctypes.

The planner and the analysis compute v_inf, q_eff, tau0 and the force ratios with the same code
as the LAMMPS styles. Every function takes numpy arrays (broadcast together) and returns arrays.
"""

from __future__ import annotations

import ctypes
import dataclasses
import os
from pathlib import Path

import numpy as np

_DOUBLE_P = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")


@dataclasses.dataclass
class Scene:
    """Scene parameters (SI); defaults are the paper's section 2.3 settings."""

    efield: float = 100.0           # |E|, V/m
    zeta: float = 1e-3              # |zeta|, V
    viscosity: float = 1e-3         # Pa s
    rel_permittivity: float = 78.0
    particle_density: float = 2500.0
    fluid_density: float = 1000.0
    hamaker: float = 5e-20          # J
    gravity: float = 9.81           # m/s^2
    temperature: float = 298.15     # K


class _CScene(ctypes.Structure):
    _fields_ = [(f.name, ctypes.c_double) for f in dataclasses.fields(Scene)]


def _library_path() -> Path:
    from .plugin import plugin_dir

    return Path(os.environ.get("EPD_CORE_LIB", Path(plugin_dir()) / "libepdcore.so"))


_lib = None


def _core():
    global _lib
    if _lib is None:
        path = _library_path()
        if not path.is_file():
            raise RuntimeError(f"{path} not found: run tools/setup.sh to build the core")
        lib = ctypes.CDLL(str(path))
        scene_p = ctypes.POINTER(_CScene)
        for name in ("epd_vacuum_permittivity", "epd_default_gap_floor"):
            getattr(lib, name).restype = ctypes.c_double
            getattr(lib, name).argtypes = []
        lib.epd_smoluchowski_speed.restype = ctypes.c_double
        lib.epd_smoluchowski_speed.argtypes = [scene_p]
        for name in ("epd_terminal_speed", "epd_effective_charge"):
            getattr(lib, name).restype = None
            getattr(lib, name).argtypes = [scene_p, ctypes.c_double, _DOUBLE_P, ctypes.c_int,
                                           _DOUBLE_P]
        for name in ("epd_speed_up_time", "epd_brownian_peclet"):
            getattr(lib, name).restype = None
            getattr(lib, name).argtypes = [scene_p, _DOUBLE_P, ctypes.c_int, _DOUBLE_P]
        lib.epd_force_ratios.restype = None
        lib.epd_force_ratios.argtypes = [scene_p, _DOUBLE_P, _DOUBLE_P, _DOUBLE_P, ctypes.c_int,
                                         _DOUBLE_P]
        lib.epd_wall_lubrication_ratio.restype = None
        lib.epd_wall_lubrication_ratio.argtypes = [_DOUBLE_P, _DOUBLE_P, ctypes.c_int, _DOUBLE_P]
        _lib = lib
    return _lib


def _c(scene: Scene):
    return ctypes.byref(_CScene(**dataclasses.asdict(scene)))


def _flat(*arrays):
    shape = np.broadcast_shapes(*(np.shape(a) for a in arrays))
    flat = [np.ascontiguousarray(np.broadcast_to(np.asarray(a, float), shape)).ravel()
            for a in arrays]
    return shape, flat


def vacuum_permittivity() -> float:
    return _core().epd_vacuum_permittivity()


def default_gap_floor() -> float:
    return _core().epd_default_gap_floor()


def smoluchowski_speed(scene: Scene) -> float:
    """Eq 3."""
    return _core().epd_smoluchowski_speed(_c(scene))


def terminal_speed(scene: Scene, radius, kappa: float = 0.0) -> np.ndarray:
    """Eq 4 (kappa > 0) or Eq 3 per radius."""
    shape, (r,) = _flat(radius)
    out = np.empty_like(r)
    _core().epd_terminal_speed(_c(scene), float(kappa), r, r.size, out)
    return out.reshape(shape)


def effective_charge(scene: Scene, radius, kappa: float = 0.0) -> np.ndarray:
    """Eq 6 (kappa > 0) or Eq 7."""
    shape, (r,) = _flat(radius)
    out = np.empty_like(r)
    _core().epd_effective_charge(_c(scene), float(kappa), r, r.size, out)
    return out.reshape(shape)


def speed_up_time(scene: Scene, radius) -> np.ndarray:
    """Eq 25."""
    shape, (r,) = _flat(radius)
    out = np.empty_like(r)
    _core().epd_speed_up_time(_c(scene), r, r.size, out)
    return out.reshape(shape)


def brownian_peclet(scene: Scene, radius) -> np.ndarray:
    shape, (r,) = _flat(radius)
    out = np.empty_like(r)
    _core().epd_brownian_peclet(_c(scene), r, r.size, out)
    return out.reshape(shape)


def force_ratios(scene: Scene, radius, kappa, gap) -> np.ndarray:
    """xi1..xi6 of Table 1 and Eq 14: an array of shape broadcast(radius, kappa, gap) + (6,)."""
    shape, (r, k, h) = _flat(radius, kappa, gap)
    out = np.empty(6 * r.size)
    _core().epd_force_ratios(_c(scene), r, k, h, r.size, out)
    return out.reshape(shape + (6,))


def wall_lubrication_ratio(radius, gap) -> np.ndarray:
    """Eq 19 over Eq 5: R/h."""
    shape, (r, h) = _flat(radius, gap)
    out = np.empty_like(r)
    _core().epd_wall_lubrication_ratio(r, h, r.size, out)
    return out.reshape(shape)
