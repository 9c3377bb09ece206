"""CMakeLists.txt also builds against a LAMMPS given by install prefix or source tree, with the MPI
found by find_package(MPI) (the way a cluster build goes), and refuses an old LAMMPS."""

import os
import subprocess
import sysconfig

import pytest

from lammps_runner import ONE_SPHERE, REPO

SITE = sysconfig.get_paths()["purelib"]
NINJA = REPO / ".venv" / "bin" / "ninja"
DECK = "plugin load {so}\n" + ONE_SPHERE + """pair_style epd/vdw
pair_coeff * * 5e-20
fix f all epd/field efield 100 0 0 zeta 1e-3 viscosity 1e-3 permittivity 78
fix i all epd/integrate log none
run 10
"""


def configure(build, *defs):
    return subprocess.run(["cmake", "-S", str(REPO), "-B", str(build), "-G", "Ninja",
                           f"-DCMAKE_MAKE_PROGRAM={NINJA}", *defs],
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("mode", ["LAMMPS_ROOT", "LAMMPS_SOURCE_DIR"])
def test_build_with_find_package_mpi(mode, tmp_path):
    location = os.path.join(SITE, "lammps")
    if mode == "LAMMPS_SOURCE_DIR":
        location = os.path.join(location, "include", "lammps")    # a folder holding the headers
    build = tmp_path / "build"
    conf = configure(build, f"-D{mode}={location}",
                     f"-DMPI_CXX_COMPILER={REPO / '.venv' / 'bin' / 'mpicxx'}")
    assert conf.returncode == 0, conf.stdout + conf.stderr
    assert "Found MPI" in conf.stdout
    make = subprocess.run(["cmake", "--build", str(build)], capture_output=True, text=True,
                          timeout=300)
    assert make.returncode == 0, make.stdout[-3000:]
    so = build / "epdplugin.so"
    assert so.is_file()

    binary = os.path.join(SITE, "lammps", "lmp")
    env = {k: v for k, v in os.environ.items() if k != "LAMMPS_PLUGIN_PATH"}
    env["LD_LIBRARY_PATH"] = str(REPO / ".venv" / "lib")
    (tmp_path / "in.test").write_text(DECK.format(so=so))
    run = subprocess.run([binary, "-in", "in.test", "-log", "none"], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
    assert run.returncode == 0, run.stdout[-2000:]
    assert "Loop time" in run.stdout


def test_old_lammps_headers_are_refused(tmp_path):
    old = tmp_path / "old"
    old.mkdir()
    (old / "pointers.h").write_text("// stand-in\n")
    (old / "neighbor.h").write_text("class Neighbor { void request(void *); };\n")
    conf = configure(tmp_path / "build", f"-DLAMMPS_HEADERS={old}", "-DMPI_HEADERS=/nonexistent")
    assert conf.returncode != 0
    assert "22Jul2025 or newer is required" in conf.stdout + conf.stderr
