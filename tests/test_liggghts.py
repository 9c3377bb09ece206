"""The LIGGGHTS 3.8 host (build/liggghts-epd, Open MPI) against the LAMMPS plugin.

The decks of inputs/liggghts/ run unchanged on both hosts (`-var host lammps` selects the LAMMPS
spellings of host_lammps.in). Per-atom forces at step 0 and the state after 100 steps of
nve/sphere must equal the LAMMPS plugin's to 1e-10 relative (per atom, against the largest
magnitude of that column); the ten-particle deck on 2 Open MPI ranks (`mpirun.openmpi
--allow-run-as-root -np 2`, never the MPICH `mpiexec` of the LAMMPS wheel) must equal 1 rank;
restarts continue as on LAMMPS; bad input stops with a LIGGGHTS error naming the style, the same
text as on LAMMPS.

Without build/liggghts-epd (LIGGGHTS or Open MPI absent when the build was configured) every
test here is skipped with that reason.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from lammps_runner import LMP, MPIEXEC, REPO, read_dump

LIGGGHTS = REPO / "build" / "liggghts-epd"
DECKS = REPO / "inputs" / "liggghts"
OPENMPI_RUN = shutil.which("mpirun.openmpi") or "/usr/bin/mpirun.openmpi"
RTOL = 1e-10
STATE = ("x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz")
FORCES = ("fx", "fy", "fz")

pytestmark = pytest.mark.skipif(
    not LIGGGHTS.exists(),
    reason="build/liggghts-epd is not built: LIGGGHTS 3.8 or Open MPI was missing when build/ "
           "was configured (apt-get install liggghts libliggghts-dev openmpi-bin libopenmpi-dev, "
           "then bash tools/setup.sh)")

TWO_PARTICLE = ["in.two_lubricate", "in.two_vdw", "in.two_yukawa", "in.two_field"]


def run_deck(host: str, deck: str, workdir: Path, nprocs: int = 1, check: bool = True,
             **variables) -> subprocess.CompletedProcess:
    """Run inputs/liggghts/<deck> (or a deck text written to workdir) on `host`."""
    workdir.mkdir(parents=True, exist_ok=True)
    for f in DECKS.iterdir():
        if not (workdir / f.name).exists():
            shutil.copy(f, workdir / f.name)
    args = ["-in", deck, "-log", f"log.{host}", "-echo", "screen", "-var", "host", host]
    for name, value in variables.items():
        args += ["-var", name, str(value)]
    if host == "liggghts":
        cmd = [str(LIGGGHTS), *args]
        if nprocs > 1:
            cmd = [OPENMPI_RUN, "--allow-run-as-root", "-np", str(nprocs), *cmd]
    else:
        cmd = [str(LMP), *args]
        if nprocs > 1:
            cmd = [str(MPIEXEC), "-n", str(nprocs), *cmd]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    # LIGGGHTS prints some messages in Latin-1 (its trade-mark sign)
    proc = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, errors="replace",
                          timeout=300, env=env, stdin=subprocess.DEVNULL)
    if check and proc.returncode != 0:
        raise RuntimeError(f"{host} failed on {deck} (rc={proc.returncode}):\n"
                           + "\n".join((proc.stdout + proc.stderr).splitlines()[-30:]))
    return proc


def final_frame(workdir: Path) -> dict[str, np.ndarray]:
    return read_dump(workdir / "dump.forces")[-1]


def assert_close(a: dict, b: dict, columns, rtol=RTOL, what=""):
    assert np.array_equal(a["id"], b["id"])
    for c in columns:
        scale = np.max(np.abs(b[c]))
        if scale == 0.0:  # a column zero by symmetry (vz of a pair in a plane) is zero on both
            assert np.array_equal(a[c], b[c]), f"{what}: {c} is zero on one host only"
            continue
        err = np.max(np.abs(a[c] - b[c])) / scale
        assert err <= rtol, f"{what}: {c} differs by {err:.3g} relative (tolerance {rtol:g})"


def on_both_hosts(deck, tmp_path, **variables):
    lig = tmp_path / "liggghts"
    lmp = tmp_path / "lammps"
    run_deck("liggghts", deck, lig, **variables)
    run_deck("lammps", deck, lmp, **variables)
    return final_frame(lig), final_frame(lmp)


def test_launcher_command_line(tmp_path):
    """-in, -var, -log, -echo, -screen work as in liggghts (the LAMMPS class parses them)."""
    for f in DECKS.iterdir():
        shutil.copy(f, tmp_path / f.name)
    proc = subprocess.run([str(LIGGGHTS), "-in", "in.two_vdw", "-var", "steps", "3", "-log",
                           "my.log", "-echo", "log", "-screen", "none"], cwd=tmp_path,
                          capture_output=True, text=True, errors="replace", timeout=120,
                          stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Loop time" not in proc.stdout, "-screen none still printed the run"
    log = (tmp_path / "my.log").read_text(errors="replace")
    assert "pair_style epd/vdw" in log and "Loop time" in log and "run 3" in log
    assert read_dump(tmp_path / "dump.forces")[-1]["timestep"] == 3


@pytest.mark.parametrize("deck", TWO_PARTICLE + ["in.ten"])
def test_forces_equal_lammps(deck, tmp_path):
    lig, lmp = on_both_hosts(deck, tmp_path)
    assert lig["timestep"] == 0
    assert np.all(np.abs(lmp["fx"]) > 0.0), "a particle without force: the deck checks nothing"
    assert_close(lig, lmp, FORCES, what=deck)


@pytest.mark.parametrize("deck", TWO_PARTICLE + ["in.ten"])
def test_trajectory_equals_lammps(deck, tmp_path):
    """100 steps of nve/sphere; every 10th frame is compared."""
    lig_dir, lmp_dir = tmp_path / "liggghts", tmp_path / "lammps"
    run_deck("liggghts", deck, lig_dir, steps=100, dump_every=10)
    run_deck("lammps", deck, lmp_dir, steps=100, dump_every=10)
    lig, lmp = read_dump(lig_dir / "dump.forces"), read_dump(lmp_dir / "dump.forces")
    assert [f["timestep"] for f in lig] == list(range(0, 101, 10))
    assert len(lmp) == len(lig)
    moved = np.max(np.abs(lig[-1]["vx"] - lig[0]["vx"]))
    assert moved > 0.0, "the velocities did not change: the trajectory checks nothing"
    for a, b in zip(lig, lmp):
        assert_close(a, b, STATE, what=f"{deck} step {a['timestep']}")


@pytest.mark.parametrize("deck", ["in.ten", "in.two_across_ranks"])
def test_two_openmpi_ranks_equal_one(deck, tmp_path):
    """in.two_across_ranks has a pair 19 um beyond the sub-domain boundary: LIGGGHTS's granular
    ghost shell (half the ghost cut-off) alone would miss it."""
    one, two = tmp_path / "one", tmp_path / "two"
    run_deck("liggghts", deck, one, steps=100, dump_every=100)
    proc = run_deck("liggghts", deck, two, nprocs=2, steps=100, dump_every=100, py=2)
    assert "on 2 procs" in proc.stdout
    assert_close(final_frame(two), final_frame(one), STATE, rtol=1e-12, what=deck)


def test_granular_contact_overlay(tmp_path):
    """pair gran + fix wall/gran under the EPD styles (in.ten_gran): without contacts the state
    after 100 steps is that of in.ten, on 1 and 2 ranks; pushed into overlap, gran adds its
    repulsion."""
    plain, gran, gran2 = tmp_path / "plain", tmp_path / "gran", tmp_path / "gran2"
    run_deck("liggghts", "in.ten", plain, steps=100, dump_every=100)
    run_deck("liggghts", "in.ten_gran", gran, steps=100, dump_every=100)
    run_deck("liggghts", "in.ten_gran", gran2, nprocs=2, steps=100, dump_every=100, py=2)
    assert_close(final_frame(gran), final_frame(plain), STATE, rtol=1e-12, what="no contact")
    assert_close(final_frame(gran2), final_frame(plain), STATE, rtol=1e-12, what="2 ranks")
    # atom 2 moved 100 nm in -x, into atom 1 (gap 36 nm, overlap about 11 nm)
    data = (DECKS / "data.ten").read_text().replace(
        "2 1 9.25458e-06 2500 1.6032839e-05", "2 1 9.25458e-06 2500 1.5932839e-05")
    for work, deck in ((plain, "in.ten"), (gran, "in.ten_gran")):
        (work / "data.ten").write_text(data)
        run_deck("liggghts", deck, work, steps=0)
    a, b = final_frame(plain), final_frame(gran)
    x = np.column_stack([a["x"], a["y"], a["z"]])
    normal = (x[1] - x[0]) / np.linalg.norm(x[1] - x[0])
    push = np.column_stack([b[c] - a[c] for c in FORCES])
    assert push[1] @ normal > 1e-12, "no contact repulsion of atom 2 from atom 1"
    assert np.allclose(push[0], -push[1], rtol=1e-6, atol=0.0)
    assert np.all(push[2:] == 0.0), "gran acted on atoms without contact"


def test_restart_continues_as_on_lammps(tmp_path):
    """in.ten to step 50, restart file, 50 more steps from it (settings of the three pair styles
    from the file) on both hosts."""
    frames = {}
    for host in ("liggghts", "lammps"):
        work = tmp_path / host
        run_deck(host, "in.ten_write_restart", work, steps=50, dump_every=50)
        run_deck(host, "in.ten_restart", work, steps=50, dump_every=50)
        frames[host] = final_frame(work)
        assert frames[host]["timestep"] == 100
    assert_close(frames["liggghts"], frames["lammps"], STATE, what="after restart")


def test_restart_keeps_pair_coefficients(tmp_path):
    """A lone epd/vdw (position-only force) from its restart file, coefficients included: the
    force after the restart is that of the continued run at the same step. (`clear` would drop the
    launcher's styles: the restart file is read by a second run.)"""
    work = tmp_path / "vdw"
    run_deck("liggghts", "in.two_vdw", work, steps=20, dump_every=20)
    continued = final_frame(work)
    (work / "in.write").write_text("include in.two_vdw\nwrite_restart two_vdw.restart\n")
    (work / "in.read").write_text("read_restart two_vdw.restart\nnewton off\n"
                                  "include common_end.in\n")
    run_deck("liggghts", "in.write", work, steps=20, dump_every=20)
    run_deck("liggghts", "in.read", work, steps=0)
    restarted = final_frame(work)
    assert restarted["timestep"] == 20
    assert_close(restarted, continued, ("x", "y", "z", "fx", "fy", "fz"), rtol=1e-14,
                 what="epd/vdw after restart")


BAD_DECK = """include common_start.in
region box block 0 1e-4 0 1e-4 0 1e-4 units box
create_box 1 box
create_atoms 1 single 4e-5 5e-5 5e-5 units box
set atom 1 diameter {diameter} density 2500
{command}
{coeff}
include common_end.in
"""

BAD_INPUT = [
    ("pair_style epd/lubricate -1", "pair_coeff * *", 6e-6,
     "Pair style epd/lubricate viscosity must be > 0, got -1"),
    ("pair_style epd/vdw cutof 2", "pair_coeff * * 5e-20", 6e-6,
     "Unknown pair_style epd/vdw keyword: cutof"),
    ("pair_style epd/vdw hmin abc", "pair_coeff * * 5e-20", 6e-6,
     "Illegal pair_style epd/vdw command: hmin expects a number, got 'abc'"),
    ("pair_style epd/vdw", "pair_coeff * * 5e-20 1", 6e-6,
     "Incorrect args for pair coefficients of epd/vdw"),
    ("pair_style epd/yukawa", "pair_coeff * *", 6e-6,
     "Pair style epd/yukawa requires exactly one fix epd/field"),
    ("pair_style epd/vdw", "pair_coeff * * 5e-20", 0.0,
     "Pair style epd/vdw: atom 1 has radius 0 <= 0"),
    ("fix f all epd/field efield 1 0 0 viscosity 1e-3 permittivity 78", "", 6e-6,
     "Illegal fix epd/field command: missing required keyword zeta"),
    ("fix f all epd/field efield 1 0 0 zeta 1e-3 viscosity 1e-3 permittivity 78 wall xmid 0", "",
     6e-6, "Fix epd/field wall face must be one of xlo xhi ylo yhi zlo zhi, got xmid"),
    ("fix f all epd/field efield 1 0 0 zeta 1e-3 viscosity 0 permittivity 78", "", 6e-6,
     "Fix epd/field viscosity must be > 0, got 0"),
    ("fix f all epd/field efield 1 0 0 zeta 1e-3 viscosity 1e-3 permittivity 78 frobnicate 1", "",
     6e-6, "Unknown fix epd/field keyword: frobnicate"),
    ("fix f all epd/field efield 1 0 0 zeta 1e-3 viscosity 1e-3 permittivity 78 "
     "wall_lubrication maybe", "", 6e-6,
     "Fix epd/field wall_lubrication must be yes or no, got maybe"),
]


@pytest.mark.parametrize("command,coeff,diameter,message", BAD_INPUT,
                         ids=[b[3][:40] for b in BAD_INPUT])
def test_bad_input_is_a_liggghts_error_naming_the_style(command, coeff, diameter, message,
                                                        tmp_path):
    outputs = {}
    for host in ("liggghts", "lammps"):
        work = tmp_path / host
        work.mkdir()
        (work / "in.bad").write_text(BAD_DECK.format(command=command, coeff=coeff,
                                                     diameter=diameter))
        proc = run_deck(host, "in.bad", work, check=False)
        outputs[host] = proc.stdout + proc.stderr
        assert proc.returncode != 0, f"{host} accepted: {command}"
        errors = [line for line in outputs[host].splitlines() if line.startswith("ERROR")]
        assert errors, f"{host} stopped without an ERROR line:\n{outputs[host][-2000:]}"
        assert message in errors[0], f"{host}: {errors[0]!r} does not say {message!r}"
