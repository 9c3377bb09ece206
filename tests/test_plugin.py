"""The plugin is found through the wheel's `lammps.plugins` entry point and by `plugin load`."""

import os
import subprocess

import pytest

from lammps_runner import ONE_SPHERE, PLUGIN, REPO, run_lammps

DECK = ONE_SPHERE + """pair_style epd/lubricate 1e-3
pair_coeff * *
fix field all epd/field efield 100 0 0 zeta 1e-3 viscosity 1e-3 permittivity 78
run 0
"""


def test_entry_point_loads_styles_without_plugin_command(tmp_path):
    result = run_lammps(DECK, tmp_path)
    assert "Loaded 1 plugins from" in result.output


def test_explicit_plugin_load_with_entry_point_active(tmp_path):
    result = run_lammps(f"plugin load {PLUGIN}\n" + DECK, tmp_path)
    assert result.returncode == 0


def test_explicit_plugin_load_with_bare_binary(tmp_path):
    import lammps

    binary = os.path.join(os.path.dirname(lammps.__file__), "lmp")
    env = {k: v for k, v in os.environ.items() if k != "LAMMPS_PLUGIN_PATH"}
    env["LD_LIBRARY_PATH"] = str(REPO / ".venv" / "lib")
    (tmp_path / "in.test").write_text(DECK)
    bare = subprocess.run([binary, "-in", "in.test"], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=60, stdin=subprocess.DEVNULL)
    assert "Unrecognized pair style 'epd/lubricate'" in bare.stdout + bare.stderr
    (tmp_path / "in.test").write_text(f"plugin load {PLUGIN}\n" + DECK)
    loaded = subprocess.run([binary, "-in", "in.test"], cwd=tmp_path, env=env,
                            capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
    assert loaded.returncode == 0, loaded.stdout[-2000:]
    assert loaded.stdout.count("Loading plugin: EPD") == 5    # 3 pair + 2 fix styles


@pytest.mark.parametrize("name", ["epd_lubricate", "epd_vdw", "epd_yukawa"])
def test_python_module_sees_plugin_styles(name):
    """`import lammps` also applies the entry point (LAMMPS_PLUGIN_PATH) in-process."""
    code = ("from lammps import lammps; lmp = lammps(cmdargs=['-log', 'none', '-screen', 'none']);"
            "print(lmp.has_style('pair', '%s'))" % name.replace("_", "/"))
    env = dict(os.environ, LD_LIBRARY_PATH=str(REPO / ".venv" / "lib"))
    proc = subprocess.run([str(REPO / ".venv" / "bin" / "python"), "-c", code], env=env,
                          capture_output=True, text=True, timeout=60)
    assert proc.stdout.strip().endswith("True"), proc.stdout + proc.stderr
