"""inputs/paper_scene.toml is the one definition of the paper's parameters: the tools read it,
and every deck of inputs/ that repeats a value as an index variable agrees with it."""

from __future__ import annotations

import ctypes
import math
import re

import numpy as np
import pytest

from epd_tools import core, runner, scene
from lammps_runner import REPO

DECKS = ["in.paper_epd", "in.speedup", "in.wall_approach", "in.headon", "in.terminal_velocity",
         "in.dense_2k", "in.polydisperse_10k"]           # (in.polydisperse_100k includes the 10k deck)
GEOMETRY = {"seed", "natoms", "L", "Rmin", "Rmax"}           # the paper deck's scene only


def index_variables(deck: str) -> dict[str, str]:
    text = (REPO / "inputs" / deck).read_text()
    return dict(re.findall(r"^variable\s+(\w+)\s+index\s+(\S+)", text, re.M))


@pytest.mark.no_plugin
@pytest.mark.parametrize("deck", DECKS)
def test_deck_variables_match_the_scene_file(deck):
    paper = scene.paper()
    found = index_variables(deck)
    checked = 0
    for name in [*scene.DECK_VARIABLES, "Ex"]:
        if name not in found or (name in GEOMETRY and deck != "in.paper_epd"):
            continue
        assert float(found[name]) == scene.deck_value(paper, name), (deck, name, found[name])
        checked += 1
    assert checked >= 5, (deck, found)


@pytest.mark.no_plugin
def test_scene_file_is_complete_and_read_by_the_tools():
    paper = scene.paper()
    assert set(paper) == set(scene.KEYS)
    s = core.Scene()
    assert (s.efield, s.zeta, s.viscosity, s.rel_permittivity, s.particle_density,
            s.fluid_density, s.hamaker) == (paper["efield"], abs(paper["zeta"]),
                                            paper["viscosity"], paper["permittivity"],
                                            paper["rho_p"], paper["rho_f"], paper["hamaker"])
    from epd_tools import plan_options
    defaults = {s.name: s.default for s in plan_options.SPECS}
    for key in ("efield", "zeta", "viscosity", "permittivity", "rho_p", "rho_f", "natoms",
                "rmin", "rmax", "seed", "electrode"):
        assert defaults[key] == paper[key], key


def test_core_defaults_are_the_scene_file():
    """The C++ core keeps defaults of its own (epd::SceneParameters, for its unit tests and the
    planner's C calls): they are the scene file's, so there is one definition."""
    assert core.core_default_scene() == core.Scene()


def test_gap_floor_is_the_cores():
    assert scene.paper()["hmin"] == core.default_gap_floor()


def test_ctypes_layout_is_checked():
    lib = core._core()
    assert lib.epd_capi_version() == core.CAPI_VERSION
    assert lib.epd_scene_size() == ctypes.sizeof(core._CScene)

    class Short(ctypes.Structure):
        _fields_ = [("efield", ctypes.c_double)]

    class FakeLib:
        epd_capi_version = lib.epd_capi_version
        epd_scene_size = lib.epd_scene_size

    saved = core._CScene
    try:
        core._CScene = Short
        with pytest.raises(RuntimeError, match="struct epd_scene"):
            core._check_layout(FakeLib(), REPO / "build" / "libepdcore.so")
    finally:
        core._CScene = saved


def test_approach_times_from_the_core_match_the_closed_forms():
    s = core.Scene()
    v = core.smoluchowski_speed(s)
    for radius, h0, h in ((50e-6, 50e-6, 50e-9), (1e-6, 1e-6, 4e-10)):
        wall = ((h0 - h) + radius * math.log(h0 / h)) / v
        assert core.wall_approach_time(s, radius, h0, h) == pytest.approx(wall, rel=1e-13)
        pair = ((h0 - h) + 0.25 * radius * math.log(h0 / h)) / v
        assert core.headon_approach_time(s, radius, h0, h) == pytest.approx(pair, rel=1e-13)
    r = np.array([1e-6, 5e-6, 50e-6])
    length = core.lubrication_length(lambda g: core.wall_lubrication_ratio(r[:, None], g), r,
                                     4e-10)
    np.testing.assert_allclose(length, r * np.log(r / 4e-10), rtol=1e-13)


@pytest.mark.no_plugin
def test_one_loop_line_reader():
    text = ("Loop time of 1.5 on 1 procs for 200 steps with 100 atoms\n...\n"
            "Loop time of 2.25 on 2 procs for 1234 steps with 99 atoms\n")
    assert runner.loop_line(text) == (2.25, 2, 1234, 99)
    assert runner.loop_line("no run") is None
