"""The C++ physics core's unit tests (build/epd_core_tests), run from pytest."""

import re
import subprocess

from lammps_runner import REPO


def test_core_unit_tests_pass():
    binary = REPO / "build" / "epd_core_tests"
    assert binary.is_file(), "build/epd_core_tests missing: run tools/setup.sh"
    proc = subprocess.run([str(binary)], capture_output=True, text=True, timeout=60)
    summary = re.search(r"^(\d+) passed, (\d+) failed$", proc.stdout, re.M)
    assert summary, proc.stdout[-2000:]
    failures = [line for line in proc.stdout.splitlines() if line.startswith("FAIL")]
    assert proc.returncode == 0 and int(summary.group(2)) == 0, "\n".join(failures)
    assert int(summary.group(1)) >= 50
