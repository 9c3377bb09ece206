"""Property-based fuzz suite (hypothesis) over decks of all EPD styles (issue 12).

Decks are drawn from the documented grammar of fix epd/field, fix epd/integrate, pair_style
epd/lubricate and epd/vdw (tests/fuzz_decks.py): keywords in any order, values across and beyond
their valid ranges, radii from 1e-9 to 1e-2 m, overlapping, touching and coincident atoms,
atoms on and behind the electrode, one to a few hundred atoms, fixed and adaptive steps,
fix nve/sphere or fix epd/integrate, newton on and off, 1 and 2 MPI ranks. Each deck must give

* a LAMMPS error (an ERROR line, no crash, no hang; always when a value lies outside its
  documented range), never a "Non-numeric" error of LAMMPS itself (a NaN that got through), or
* a run whose every number (thermo, final positions, velocities, forces) is finite, whose atoms
  are in the box, in front of every electrode and, with fix epd/integrate, no deeper into it
  than they started (or than hmin), and whose deposition log has one line per deposited atom
  and no line for any other.

The normal run draws a fixed set of 100 examples (derandomize=True, under a minute); `pytest
tests/test_fuzz.py --fuzz-long` draws random ones for much longer (`--fuzz-examples N`, default
2000). Every failure found is kept in REGRESSIONS below as an explicit deck.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

import fuzz_decks
from fuzz_decks import DeckSpec, Wall
from lammps_runner import read_dump, run_lammps
from test_bad_input import CRASH_PATTERNS

TIMEOUT = 120.0
NORMAL_EXAMPLES = 100


def check_deck(spec: DeckSpec, workdir: Path) -> str:
    """Runs the deck and asserts the properties; returns "error: ..." or "ran"."""
    workdir.mkdir(parents=True, exist_ok=True)
    deck = spec.render(workdir)
    try:
        res = run_lammps(deck, workdir, nprocs=spec.nprocs, timeout=TIMEOUT, check=False)
    except subprocess.TimeoutExpired:
        pytest.fail(f"hang: no end within {TIMEOUT} s\n{deck}\n{spec!r}")
    where = f"\n--- deck\n{deck}\n--- spec\n{spec!r}\n--- output\n{res.output[-2500:]}"
    assert 0 <= res.returncode < 128, f"crash (rc={res.returncode}){where}"
    for pat in CRASH_PATTERNS:
        assert pat not in res.output, f"crash marker {pat!r}{where}"
    if res.returncode != 0:
        errors = res.error_lines
        assert errors, f"exit code {res.returncode} without an ERROR line{where}"
        text = "\n".join(errors)
        assert "Non-numeric" not in text, f"a NaN got through to LAMMPS{where}"
        # the deck's last `run 0` starts from where the run left the atoms
        behind = "starts inside the electrode" in text and "Last input line: run 0" in res.output
        assert not behind, f"the run left an atom behind the electrode{where}"
        return "error: " + errors[0]
    assert not spec.must_fail, f"accepted {spec.must_fail}{where}"
    assert not res.error_lines, where
    check_finite_run(res, spec, workdir, where)
    return "ran"


def check_finite_run(res, spec: DeckSpec, workdir: Path, where: str) -> None:
    for run in res.thermo_runs():
        for name, col in run.items():
            assert np.all(np.isfinite(col)), f"thermo {name} not finite: {col}{where}"
    final = read_dump(workdir / "final.txt")[-1]
    n = len(spec.radius)
    assert final["id"].size == n, f"{final['id'].size} of {n} atoms left{where}"
    for name, col in final.items():
        if name != "timestep":
            assert np.all(np.isfinite(col)), f"final {name} not finite: {col}{where}"
    x = np.stack([final["x"], final["y"], final["z"]], axis=1)
    for d, (lo, hi) in enumerate(spec.box):
        slack = 1e-12 * (hi - lo)
        assert np.all((x[:, d] >= lo - slack) & (x[:, d] <= hi + slack)), (
            f"atom outside the box in {'xyz'[d]}: {x[:, d]}{where}")
    if not spec.integrates:
        return
    x0 = np.asarray(spec.x)
    r = np.asarray(spec.radius)
    for w in spec.walls:
        front = w.side * (x[:, w.dim] - w.coord)
        assert np.all(front >= 0.0), f"atom behind the electrode {w.face}: {front}{where}"
        g0 = w.side * (x0[:, w.dim] - w.coord) - r
        g1 = front - r
        # "at the electrode": the contact holds the gap at hmin to the accuracy of its solve
        # (a MINRES solve that stops unconverged in a contact network left 0.4 % of hmin)
        floor = np.minimum(g0, spec.hmin) - (1e-9 * r + 0.05 * spec.hmin)
        bad = np.flatnonzero(g1 < floor)
        assert bad.size == 0, (f"atoms {bad + 1} deeper into the electrode {w.face} than they "
                               f"started: gaps {g0[bad]} -> {g1[bad]}{where}")
    check_deposition_log(res, spec, final, workdir, where)


def check_deposition_log(res, spec, final, workdir, where):
    lines = [ln.split() for ln in (workdir / "deposits.log").read_text().splitlines()
             if ln.strip() and not ln.startswith("#")]
    ids = [int(float(ln[1])) for ln in lines]
    assert len(ids) == len(set(ids)), f"an atom deposited twice: {sorted(ids)}{where}"
    deposited = {int(i) for i, t in zip(final["id"], final["f_int"]) if t >= 0.0}
    assert set(ids) == deposited, (f"log {sorted(ids)} but deposited {sorted(deposited)}"
                                   f"{where}")
    assert res.thermo()["f_int"][-1] == len(ids), where
    radius = dict(zip(final["id"].astype(int), final["radius"]))
    for ln in lines:
        values = [float(w) for w in ln]
        assert all(math.isfinite(v) for v in values), f"log line {ln}{where}"
        assert values[2] == pytest.approx(radius[int(values[1])], rel=1e-12), where


@pytest.fixture
def fuzz_settings(pytestconfig):
    if pytestconfig.getoption("--fuzz-long"):
        return settings(max_examples=pytestconfig.getoption("--fuzz-examples"), deadline=None,
                        derandomize=False, print_blob=True,
                        suppress_health_check=list(HealthCheck))
    return settings(max_examples=NORMAL_EXAMPLES, deadline=None, derandomize=True,
                    database=None, suppress_health_check=list(HealthCheck))


def test_fuzz_decks(fuzz_settings):
    outcomes: dict[str, int] = {}

    @fuzz_settings
    @given(spec=fuzz_decks.decks())
    def one_deck(spec):
        with tempfile.TemporaryDirectory(prefix="epd_fuzz_") as tmp:
            outcome = check_deck(spec, Path(tmp))
        key = re.sub(r"\s*\(/.*", "", outcome)[:90]
        outcomes[key] = outcomes.get(key, 0) + 1

    one_deck()
    ran = outcomes.get("ran", 0)
    print("\nfuzz outcomes:\n" + "\n".join(f"{n:5d}  {k}" for k, n in
                                           sorted(outcomes.items(), key=lambda kv: -kv[1])))
    # the suite must exercise both sides: decks that run, and decks that are refused
    assert ran > 0 and sum(outcomes.values()) > ran, outcomes


# --------------------------------------------------------------------------------------------
# every failure the fuzzer found, as an explicit deck
# --------------------------------------------------------------------------------------------
_FIELD = "fix field all epd/field efield 0 0 100 zeta -1e-3 viscosity 1e-3 permittivity 78"
_INTEGRATE = "fix int all epd/integrate log deposits.log"

REGRESSIONS: dict[str, DeckSpec] = {
    # Two ranks each held an atom behind an electrode: both called error->one and MPI_Abort at
    # once, and the run often ended (rc 1) with no ERROR line at all. Fixed: the check is
    # collective and names the atom of lowest ID (error->all).
    "behind-two-electrodes-two-ranks": DeckSpec(
        boundary=("p", "p", "f"), box=((0.0, 1e-5),) * 3, radius=[2e-7, 2e-7],
        x=[(5e-6, 5e-6, 0.5e-6), (5e-6, 5e-6, 9.5e-6)], v=[(0.0, 0.0, 0.0)] * 2,
        field=_FIELD + " wall zlo 1e-6 wall zhi 9e-6", integrator=_INTEGRATE,
        walls=[Wall(2, 1, 1e-6), Wall(2, -1, 9e-6)], timestep=1e-9, nsteps=5, nprocs=2,
        skin=2e-7, must_fail="atom 1 behind the electrode zlo"),
}


# Larger decks that the fuzz suite drew, as JSON ({"why": ..., "spec": DeckSpec fields, and
# "xfail": the reason, for a failure reported but not fixed}).
REGRESSION_DIR = Path(__file__).resolve().parent / "fuzz_regressions"
KNOWN_FAILURES: dict[str, str] = {}
for _path in sorted(REGRESSION_DIR.glob("*.json")):
    REGRESSIONS[_path.stem] = fuzz_decks.spec_from_json(_path)
    if "xfail" in json.loads(_path.read_text()):
        KNOWN_FAILURES[_path.stem] = json.loads(_path.read_text())["xfail"]


@pytest.mark.parametrize("name", [
    pytest.param(n, marks=pytest.mark.xfail(strict=True, reason=KNOWN_FAILURES[n]))
    if n in KNOWN_FAILURES else n for n in REGRESSIONS])
def test_fuzz_regression(name, tmp_path):
    spec = REGRESSIONS[name]
    # a race of ranks aborting at once showed about one time in twenty: errors on two ranks
    # run ten times
    for k in range(10 if spec.must_fail and spec.nprocs > 1 else 1):
        outcome = check_deck(spec, tmp_path / str(k))
        if spec.must_fail:
            assert outcome.startswith("error"), outcome


@pytest.mark.parametrize("mode", ["freeze", "contact"])
def test_brownian_noise_does_not_cross_the_electrode(mode, tmp_path):
    """A 1-nm sphere 10 nm from the electrode at 1000 K, steps of 0.1 us (its diffusion length
    per step, sqrt(2 D dt), is 20 nm). With deposit freeze it deposits at hmin; with deposit
    contact the noise, a force inside the contact solve, is reflected by the electrode (found
    by the fuzz suite when the noise was a displacement added after the solve: a deposited atom
    was pushed behind the electrode plane)."""
    spec = DeckSpec(boundary=("f", "p", "p"), box=((-1e-6, 1e-6), (0.0, 1e-6), (0.0, 1e-6)),
                    radius=[1e-9], x=[(1.1e-8, 5e-7, 5e-7)], v=[(0.0, 0.0, 0.0)],
                    field="fix field all epd/field efield 0 0 0 zeta -1e-3 viscosity 1e-3 "
                          "permittivity 78 wall xlo 0",
                    integrator="fix int all epd/integrate temperature 1000 seed 3 "
                               f"deposit {mode} log deposits.log",
                    walls=[Wall(0, 1, 0.0)], timestep=1e-7, nsteps=20, skin=1e-8)
    assert check_deck(spec, tmp_path) == "ran"
