"""`epd report --quick --cases 1,2`: the error-against-run-time report on the two cheapest
reference cases (free speed-up, approach to the electrode) writes its three outputs and meets
the benchmarks of the issue for these cases.
"""

from __future__ import annotations

import csv
import os
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest

from lammps_runner import REPO, VENV_BIN

EPD = VENV_BIN / "epd"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("report")
    env = dict(os.environ, OMP_NUM_THREADS="1")
    proc = subprocess.run([str(EPD), "report", "--quick", "--cases", "1,2", "--out", str(out)],
                          cwd=REPO, capture_output=True, text=True, timeout=180, env=env,
                          stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return out


def test_outputs_exist(report):
    for name in ("report.csv", "report.md", "work_precision.png"):
        assert (report / name).is_file(), name
        assert (report / name).stat().st_size > 0, name


def test_png_is_valid_image(report):
    data = (report / "work_precision.png").read_bytes()
    assert data[:8] == PNG_SIGNATURE
    # IHDR is the first chunk: length 13, then width and height (big endian)
    length, kind = struct.unpack(">I4s", data[8:16])
    width, height = struct.unpack(">II", data[16:24])
    assert kind == b"IHDR" and length == 13
    assert width >= 200 and height >= 200
    assert data[-8:-4] == b"IEND"
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.image as mpimg
    img = mpimg.imread(report / "work_precision.png")
    assert img.shape[:2] == (height, width)
    assert np.ptp(img[..., :3]) > 0.1            # not a blank canvas


def benchmark_lines(report) -> dict[str, str]:
    lines = {}
    for line in (report / "report.md").read_text().splitlines():
        if line.startswith("- **") and " case " in line:
            case = line.split(" case ", 1)[1].split()[0]
            lines[case] = line
    return lines


@pytest.mark.parametrize("case", ["1", "2"])
def test_benchmark_passes(report, case):
    lines = benchmark_lines(report)
    assert case in lines, f"no benchmark line for case {case}: {sorted(lines)}"
    assert lines[case].startswith("- **PASS**"), lines[case]


def read_rows(report) -> list[dict[str, str]]:
    with (report / "report.csv").open(newline="") as fh:
        return list(csv.DictReader(fh))


def test_csv_has_both_cases(report):
    rows = read_rows(report)
    cases = {r["case"].split()[0] for r in rows}
    assert {"1", "2"} <= cases
    assert not [r for r in rows if r["status"] == "failed"]


def test_case2_adaptive_error(report):
    """Case 2 (R = 50 um, h = R -> 1e-3 R): some run of the quick adapt ladder reaches a
    relative error below 1e-3 in at most 1000 steps."""
    rows = [r for r in read_rows(report)
            if r["case"] == "2 wall approach R=50um" and r["scheme"] == "adapt"
            and r["status"] == "ok"]
    assert rows, "no adapt rows for case 2"
    good = [r for r in rows if float(r["steps"]) <= 1000 and float(r["error"]) < 1e-3]
    assert good, [(r["parameter"], r["steps"], r["error"]) for r in rows]


def test_case1_epd_integrate_exact(report):
    """Case 1: fix epd/integrate follows Eq 24 to round-off (error far below nve/sphere's)."""
    rows = [r for r in read_rows(report) if r["case"].startswith("1 ")
            and r["scheme"] in ("fixed", "adapt") and r["status"] == "ok"]
    assert rows
    assert all(float(r["error"]) < 1e-12 for r in rows)


def test_cases_option_takes_the_10k_scene():
    """--cases knows case 5 (the 10k scene) and names the valid numbers otherwise."""
    from epd_tools.report import parse_cases
    assert parse_cases("5,1") == [1, 5]
    with pytest.raises(SystemExit, match="1,2,3,4,5"):
        parse_cases("6")
