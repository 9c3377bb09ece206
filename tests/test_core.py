"""The C++ core's unit tests, run from pytest: the physics (build/epd_core_tests) and the
integrator's algorithm on a one-rank serial host (build/epd_algorithm_tests, and the whole
integrator in build/epd_integrate_tests), and that the core includes no host header."""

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


def test_core_includes_no_host_header():
    """The core (and its serial-host tests) includes only its own headers, the standard library
    and Eigen (the sparse LU of the direct solve): no LAMMPS, LIGGGHTS or MPI header, so that
    any host can take it as it is."""
    core = REPO / "src-plugin" / "core"
    own = {p.name for p in core.rglob("*.h")}
    files = sorted(core.rglob("*.h")) + sorted(core.rglob("*.cpp"))
    assert any(p.name == "epd_integrate.h" for p in files)
    foreign = []
    for path in files:
        for line in path.read_text().splitlines():
            quoted = re.match(r'\s*#\s*include\s+"([^"]+)"', line)
            if quoted and quoted.group(1) not in own:
                foreign.append(f"{path.relative_to(REPO)}: {line.strip()}")
            angled = re.match(r"\s*#\s*include\s+<([^>]+)>", line)
            kept = angled and angled.group(1).startswith("Eigen/")
            if angled and not kept and ("/" in angled.group(1) or angled.group(1).endswith(".h")):
                foreign.append(f"{path.relative_to(REPO)}: {line.strip()}")
    assert not foreign, "\n".join(foreign)
