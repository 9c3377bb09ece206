"""Shared pytest fixtures for the EPD plugin tests.

- Every test needs the built plugin (build/epdplugin.so, registered with .venv/bin/lmp by the
  epd-tools package). If it is missing or the styles do not load, the tests FAIL (not skip):
  CI must prove the plugin. Tests that do not run LAMMPS can opt out with
  ``@pytest.mark.no_plugin``.
- ``workdir``: a fresh directory per test for LAMMPS input, log and dump files.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from lammps_runner import LMP, PLUGIN, run_lammps  # noqa: E402

_PROBE_DECK = """\
units si
atom_style sphere
boundary f f f
region box block 0 1e-3 0 1e-3 0 1e-3
create_box 1 box
create_atoms 1 single 5e-4 5e-4 5e-4
set atom * diameter 2e-5 density 2500
comm_modify vel yes
pair_style hybrid/overlay epd/lubricate 1e-3 epd/vdw
pair_coeff * * epd/lubricate
pair_coeff * * epd/vdw 5e-20
fix field all epd/field efield 100 0 0 zeta -1e-3 viscosity 1e-3 permittivity 78 wall xlo 0
run 0
"""


def pytest_addoption(parser):
    group = parser.getgroup("epd fuzz suite (tests/test_fuzz.py)")
    group.addoption("--fuzz-long", action="store_true", default=False,
                    help="draw random fuzz decks (not the fixed set of the normal run), "
                         "--fuzz-examples of them, keeping failures in .hypothesis/")
    group.addoption("--fuzz-examples", type=int, default=2000,
                    help="number of decks drawn with --fuzz-long (default 2000)")


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "no_plugin: the test does not need the EPD LAMMPS plugin")


@pytest.fixture(autouse=True)
def _require_epd_plugin(request):
    """Autouse: every test not marked no_plugin depends on the session fixture epd_plugin."""
    if request.node.get_closest_marker("no_plugin") is None:
        request.getfixturevalue("epd_plugin")


@pytest.fixture(scope="session")
def epd_plugin(tmp_path_factory) -> Path:
    """The plugin file, after proving that `.venv/bin/lmp` knows all three EPD styles."""
    if not LMP.exists():
        pytest.fail(f"{LMP} is missing: run tools/setup.sh", pytrace=False)
    if not PLUGIN.exists():
        pytest.fail(f"{PLUGIN} is missing: the EPD plugin has not been built", pytrace=False)
    res = run_lammps(_PROBE_DECK, tmp_path_factory.mktemp("plugin_probe"), check=False,
                     timeout=120)
    if res.returncode != 0:
        pytest.fail("`.venv/bin/lmp` cannot use the EPD styles (is epd-tools installed?):\n"
                    + "\n".join(res.output.splitlines()[-20:]), pytrace=False)
    return PLUGIN


@pytest.fixture
def workdir(tmp_path) -> Path:
    """A fresh working directory for one LAMMPS run (or a few, in sub-folders)."""
    return tmp_path
