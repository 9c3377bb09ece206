"""The C++ core's unit tests, run from pytest: the physics (build/epd_core_tests) and the
integrator's algorithm on a one-rank serial host (build/epd_algorithm_tests, and the whole
integrator in build/epd_integrate_tests)."""

import re
import subprocess

import pytest

from lammps_runner import REPO


@pytest.mark.parametrize("name, at_least", [("epd_core_tests", 50), ("epd_algorithm_tests", 25),
                                            ("epd_integrate_tests", 40)])
def test_core_unit_tests_pass(name, at_least):
    binary = REPO / "build" / name
    assert binary.is_file(), f"build/{name} missing: run tools/setup.sh"
    proc = subprocess.run([str(binary)], capture_output=True, text=True, timeout=60)
    summary = re.search(r"^(\d+) passed, (\d+) failed$", proc.stdout, re.M)
    assert summary, proc.stdout[-2000:]
    failures = [line for line in proc.stdout.splitlines() if line.startswith("FAIL")]
    assert proc.returncode == 0 and int(summary.group(2)) == 0, "\n".join(failures)
    assert int(summary.group(1)) >= at_least
