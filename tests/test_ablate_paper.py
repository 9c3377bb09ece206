"""`epd paper` and `epd ablate` end to end on a reduced paper scene (the full ones are the
README's main job and a documented recipe)."""

import subprocess

import numpy as np

from lammps_runner import REPO

EPD = str(REPO / ".venv" / "bin" / "epd")
SMALL = ["--var", "natoms", "12", "--var", "Rmax", "20e-6", "--var", "L", "3e-4"]


def png_size(path):
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


def test_paper_main_job_small(tmp_path):
    proc = subprocess.run([EPD, "paper", "--workdir", str(tmp_path), *SMALL], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "12 particles deposited" in proc.stdout
    assert "Spearman rank correlation" in proc.stdout
    log = np.loadtxt(tmp_path / "deposition.log", ndmin=2)
    assert log.shape == (12, 7) and np.all(log[:, 0] > 0)
    for name in ("deposited_vs_time.png", "velocity.png", "packing_profile.png"):
        assert png_size(tmp_path / "analysis" / name) == (640, 480)


def test_ablate_small(tmp_path):
    proc = subprocess.run([EPD, "ablate", "--out", str(tmp_path), *SMALL], capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    text = (tmp_path / "ablation.md").read_text()
    rows = [r for r in text.splitlines()[2:] if r.startswith("|")]
    assert [r.split("|")[1].strip() for r in rows] == ["full model", "no inertia",
                                                        "no lubrication", "no vdW",
                                                        "accurate resistances"]
    assert "Accurate resistances against the full model" in text
    assert "over 12 particles" in text
    for r in rows:
        assert r.split("|")[2].strip() == "12/12"
    # Without lubrication the particles arrive on their straight-line schedule (no delay from the
    # electrode's R ln(R/hmin)/v_inf); with it every class is delayed.
    def delays(row):
        return np.array([float(c) for c in row.split("|")[8:-1]])
    full, nolub = delays(rows[0]), delays(rows[2])
    assert np.all(np.nan_to_num(full, nan=1e9) > np.nan_to_num(nolub, nan=-1e9))
    assert png_size(tmp_path / "ablation.png") == (640, 480)
