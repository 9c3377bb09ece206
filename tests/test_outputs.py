"""What users see: the progress bar of a LAMMPS run (on a terminal only), the deposit structure
(freud: contacts, coordination, g(r)) and the 3D pictures and movie (OVITO), on a small run of the
paper scene (`epd paper --var natoms 12`)."""

from __future__ import annotations

import csv
import fcntl
import os
import pty
import struct
import subprocess
import termios
import time
from pathlib import Path

import numpy as np
import pytest

from epd_tools import progress, render, structure
from lammps_runner import REPO, VENV_BIN

EPD = VENV_BIN / "epd"
NATOMS = 12


def epd_paper(workdir: Path, stderr=subprocess.PIPE) -> subprocess.CompletedProcess:
    env = dict(os.environ, OMP_NUM_THREADS="1")
    return subprocess.run([str(EPD), "paper", "--workdir", str(workdir), "--var", "natoms",
                           str(NATOMS)], cwd=REPO, stdout=subprocess.PIPE, stderr=stderr,
                          text=True, timeout=300, env=env, stdin=subprocess.DEVNULL)


@pytest.fixture(scope="module")
def small_run(tmp_path_factory) -> Path:
    workdir = tmp_path_factory.mktemp("paper12")
    proc = epd_paper(workdir)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "dep/s" not in proc.stderr            # no terminal: no progress bar
    (workdir / "stdout.txt").write_text(proc.stdout)
    (workdir / "stderr.txt").write_text(proc.stderr)
    return workdir


# ---------------------------------------------------------------------------- progress

@pytest.mark.no_plugin
def test_progress_reads_the_log_as_written(tmp_path):
    log = tmp_path / "log.lammps"
    log.write_text("Created 7 atoms\n  using lattice units\nStep Time Dt f_integ\n"
                   "0 0 1 0\n1000 12.5 1 3\n20")            # the last row is still being written
    p = progress.follow_file(log)
    assert (p.total, p.step, p.time, p.deposited) == (7, 1000, 12.5, 3)
    with open(log, "a") as fh:
        fh.write("00 99.5 1 7\nLoop time of 1 on 1 procs for 2000 steps with 7 atoms\n")
    p.update()
    assert (p.step, p.time, p.deposited) == (2000, 99.5, 7)


@pytest.mark.no_plugin
def test_no_progress_when_quiet_or_without_a_terminal():
    assert not progress.wanted(quiet=True)
    assert progress.wanted(quiet=False) == os.isatty(2)


def test_progress_bar_on_a_terminal(tmp_path):
    """stderr on a pseudo-terminal: the bar counts deposited particles of the run."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))
    try:
        env = dict(os.environ, OMP_NUM_THREADS="1")
        proc = subprocess.Popen([str(EPD), "paper", "--workdir", str(tmp_path), "--var",
                                 "natoms", "6", "--xfrac", "0.01"], cwd=REPO,
                                stdout=subprocess.DEVNULL, stderr=slave,
                                stdin=subprocess.DEVNULL, env=env)
        os.close(slave)
        chunks = []
        while True:
            try:
                data = os.read(master, 65536)
            except OSError:                    # the child closed the terminal
                break
            if not data:
                break
            chunks.append(data)
        assert proc.wait(timeout=300) == 0
    finally:
        os.close(master)
    text = b"".join(chunks).decode(errors="replace")
    assert "epd paper:" in text and "dep/s" in text, text[-2000:]
    assert "6/6" in text, text[-2000:]


# ---------------------------------------------------------------------------- structure

@pytest.mark.no_plugin
def test_contacts_coordination_and_electrode_of_a_known_cluster():
    r = 10e-6
    h = 4e-10
    box = np.array([[0.0, 1e-3], [0.0, 2e-4], [0.0, 2e-4]])
    # a chain along y on the electrode, crossing the periodic y boundary, and one sphere on top
    xyz = np.array([[r + h, 2e-4 - r - h / 2, 1e-4],            # 0: touches 1 through y = 0
                    [r + h, r + h / 2, 1e-4],                   # 1
                    [r + h, 3 * r + 1.5 * h, 1e-4],             # 2
                    [3 * r + 2 * h, 3 * r + 1.5 * h, 1e-4],     # 3: on top of 2
                    [r + h, 1.5e-4, 1e-4]])                     # 4: alone
    radius = np.full(5, r)
    st = structure.analyse(xyz, radius, box, 0.0, contact_gap=1e-8)
    assert sorted(map(tuple, st.pairs.tolist())) == [(0, 1), (1, 2), (2, 3)]
    np.testing.assert_allclose(st.gaps, h, atol=1e-15)
    assert st.coordination.tolist() == [1, 2, 2, 1, 0]
    assert st.electrode.tolist() == [True, True, True, False, True]
    assert np.all(np.isfinite(st.rdf)) and st.n_r[-1] > 0
    assert st.thickness == pytest.approx(4 * r + 2 * h)
    assert st.slab_rdf()[0] == pytest.approx(1 - st.r[0] / (2 * st.thickness))


def test_structure_files_of_a_run(small_run):
    out = small_run / "analysis"
    rows = list(csv.DictReader(open(out / "coordination.csv")))
    assert len(rows) == NATOMS
    touched = [int(r["touched"]) for r in csv.DictReader(open(out / "deposition.csv"))]
    contacts = sum(int(r["contacts"]) for r in rows) // 2
    # every particle deposited on a particle makes one contact (freeze keeps it at hmin)
    assert contacts >= sum(t > 0 for t in touched)
    assert sum(int(r["touches_electrode"]) for r in rows) >= sum(t < 0 for t in touched)
    rdf = np.loadtxt(out / "rdf.csv", delimiter=",", skiprows=1)
    assert rdf.shape[1] == 3 and np.all(rdf[:, 1] >= 0) and np.all(np.diff(rdf[:, 2]) >= 0)
    for png in ("coordination.png", "rdf.png"):
        assert (out / png).stat().st_size > 1000
    assert "deposit structure:" in (out / "summary.txt").read_text()


# ---------------------------------------------------------------------------- 3D pictures

def test_3d_pictures_and_movie(small_run):
    reason = render.unavailable()
    if reason:
        pytest.skip(f"3D rendering unavailable: {reason}")
    import matplotlib.image as mpimg
    from PIL import Image

    out = small_run / "analysis"
    for name in ("deposit_3d_radius.png", "deposit_3d_time.png"):
        img = mpimg.imread(out / name)
        assert img.shape[:2] == (480, 640), name
        assert np.ptp(img[..., :3]) > 0.3, name             # spheres, not a blank canvas
    movie = Image.open(out / "deposition_3d.gif")
    assert movie.n_frames >= 3
    assert "3D pictures: rendered with OVITO" in (out / "summary.txt").read_text()


def test_analyze_without_a_renderer_says_so_and_writes_the_rest(small_run, tmp_path,
                                                                 monkeypatch, capsys):
    from epd_tools import analyze

    monkeypatch.setattr(render, "unavailable", lambda: "no Vulkan loader (test)")
    out = tmp_path / "analysis"
    assert analyze.main([str(small_run / "dump.paper_epd"), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "epd analyze: warning: no 3D pictures: no Vulkan loader (test)" in err
    summary = (out / "summary.txt").read_text()
    assert "3D pictures: NOT RENDERED: no Vulkan loader (test)" in summary
    for name in ("deposition.csv", "packing_profile.csv", "coordination.csv", "rdf.csv",
                 "snapshots_00.png"):
        assert (out / name).is_file(), name
    assert not (out / "deposit_3d_radius.png").exists()
