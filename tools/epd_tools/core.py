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

from . import scene as _scene

CAPI_VERSION = 2                 # epd_capi_version() of src-plugin/core/epd_core_capi.cpp
_PAPER = _scene.paper()
_DOUBLE_P = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")


@dataclasses.dataclass
class Scene:
    """Scene parameters (SI) as the core's struct epd_scene; defaults: inputs/paper_scene.toml."""

    efield: float = float(_PAPER["efield"])             # |E|, V/m
    zeta: float = abs(float(_PAPER["zeta"]))            # |zeta|, V
    viscosity: float = float(_PAPER["viscosity"])       # Pa s
    rel_permittivity: float = float(_PAPER["permittivity"])
    particle_density: float = float(_PAPER["rho_p"])
    fluid_density: float = float(_PAPER["rho_f"])
    hamaker: float = float(_PAPER["hamaker"])           # J
    gravity: float = float(_PAPER["gravity"])           # m/s^2
    temperature: float = float(_PAPER["temperature"])   # K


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
        _check_layout(lib, path)
        scene_p = ctypes.POINTER(_CScene)
        for name in ("epd_vacuum_permittivity", "epd_default_gap_floor"):
            getattr(lib, name).restype = ctypes.c_double
            getattr(lib, name).argtypes = []
        lib.epd_default_scene.restype = None
        lib.epd_default_scene.argtypes = [scene_p]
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


def _check_layout(lib, path: Path) -> None:
    """The ctypes declarations below match the library: same interface version, same size of
    struct epd_scene (a field added on one side only fails here, not as garbage numbers)."""
    try:
        version, size = lib.epd_capi_version, lib.epd_scene_size
    except AttributeError:
        raise RuntimeError(f"{path} has no epd_capi_version/epd_scene_size: an old build, run "
                           "tools/setup.sh") from None
    version.restype = size.restype = ctypes.c_int
    version.argtypes = size.argtypes = []
    if version() != CAPI_VERSION or size() != ctypes.sizeof(_CScene):
        raise RuntimeError(f"{path}: C interface version {version()} with a {size()}-byte "
                           f"struct epd_scene, epd_tools.core expects version {CAPI_VERSION} "
                           f"and {ctypes.sizeof(_CScene)} bytes: rebuild (tools/setup.sh) or "
                           "update core.py")


def _c(scene: Scene):
    return ctypes.byref(_CScene(**dataclasses.asdict(scene)))


def _flat(*arrays):
    shape = np.broadcast_shapes(*(np.shape(a) for a in arrays))
    flat = [np.ascontiguousarray(np.broadcast_to(np.asarray(a, float), shape)).ravel()
            for a in arrays]
    return shape, flat


def core_default_scene() -> Scene:
    """The defaults of the C++ core's SceneParameters (its own copy, checked by the tests)."""
    c = _CScene()
    _core().epd_default_scene(ctypes.byref(c))
    return Scene(**{f.name: getattr(c, f.name) for f in dataclasses.fields(Scene)})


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


# ------------------------------------------------------------------------------------------
# Derived from the core's functions (no formula of their own): times of an overdamped approach.

def lubrication_length(ratio, h0, h, nodes: int = 64) -> np.ndarray:
    """Integral of ratio(g) dg from g = h to h0 (arrays broadcast): the distance a lubrication
    resistance (ratio = its value over the Stokes drag) adds to an overdamped approach.
    Gauss-Legendre in ln g: exact to round-off for ratios like R/g."""
    x, w = np.polynomial.legendre.leggauss(nodes)
    lo, hi = np.log(np.asarray(h, float))[..., None], np.log(np.asarray(h0, float))[..., None]
    half = 0.5 * (hi - lo)
    g = np.exp(half * x + 0.5 * (hi + lo))
    return np.sum(w * g * ratio(g), axis=-1) * half[..., 0]


def wall_approach_time(scene: Scene, radius, h0, h) -> np.ndarray:
    """Overdamped approach to the electrode from gap h0 to h at v_inf, the resistance the drag
    plus the electrode lubrication (Eq 19): integral of (1 + R/g) dg / v_inf."""
    r = np.asarray(radius, float)[..., None]
    extra = lubrication_length(lambda g: wall_lubrication_ratio(r, g), h0, h)
    return (np.asarray(h0, float) - h + extra) / smoluchowski_speed(scene)


def headon_approach_time(scene: Scene, radius, h0, h) -> np.ndarray:
    """Overdamped approach of a sphere to an equal fixed sphere from gap h0 to h at v_inf, the
    resistance the drag plus the pair lubrication (xi4 of Table 1)."""
    r = np.asarray(radius, float)[..., None]
    extra = lubrication_length(lambda g: force_ratios(scene, r, 0.0, g)[..., 3], h0, h)
    return (np.asarray(h0, float) - h + extra) / smoluchowski_speed(scene)
