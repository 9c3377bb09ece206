"""When a contact solve fails, and what a failed step does (fix epd/integrate with adapt).

A solve fails when the solve of the active set that holds at the end of the sweeps ends above
a relative residual of 1e-6 (and above cg_tol), or when the active set still changes after 40
sweeps; the step is then retaken 8 times shorter, up to 3 times. What is tested here:

* a sweep whose active set the loop then changes is not judged: a sphere wedged between the
  electrode (touching at hmin) and three fixed spheres (touching at 1.3 hmin, lines of centres
  45 degrees from the electrode's normal) starts with four active contacts on three velocities
  that contradict each other; its first sweep's solve stalls wherever it happens to (MINRES
  residuals from 2e-7 to 1e-2 were seen for the same system, under 1e-6 with `reproducible
  yes`, over it without), and its multipliers release the electrode, which the pairs'
  adhesion lifts the sphere off: one step of dtmax, to the closed-form gap, no retake (the
  release before this one retook that step three times and capped the next eight);
* a cg_tol looser than 1e-6 is not a failure either;
* a real failure: the 216-sphere dense deposit of `inputs/in.dense_2k` with `solver minres`
  (deposit contact, frictionless), where MINRES, on the network's graph Laplacian, reaches its
  cap of 2,000 iterations at residuals of ~1e-6 in its rest phase: from the restart file written
  at step 4,230 of `in.dense_2k -var nx 6 -var ny 6 -var nz 6 -var deposit contact
  -var solver minres` (with `run 4230`, `write_restart`, before its `run`), steps are
  retaken, the retaken steps converge, and the clock, the cap on the next steps, restart
  files and two ranks follow;
* the direct solve takes the long steps of the paper scene's rest phase (seed 13, deposit
  contact, restart at step 44,500) to round-off.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from lammps_runner import read_dump, run_lammps, write_sphere_data
from test_decks import V_INF as PAPER_V_INF, deck_text
from test_full_deposition import DENSE_CELL, min_gaps
from test_integrate import HMIN_DEFAULT as HMIN, RHO_P, field_line, header, pair_lines

FIXTURE = Path(__file__).resolve().parent / "data" / "paper_seed13_contact_step44500.restart"
V_INF = abs(PAPER_V_INF)    # Eq 3 with the decks' parameters (m/s)

R_WEDGED, R_FIXED = 5e-6, 4e-6
TILT = math.radians(45.0)    # the fixed spheres' lines of centres from the electrode's normal
PAIR_GAP0 = 1.3 * HMIN
DTMAX = 1.0
MAX_RETAKES = 3    # epd_advance.cpp


def wedged_positions() -> tuple[np.ndarray, np.ndarray]:
    """Radii and centres: the wedged sphere at hmin from the electrode x = 0 (slightly off the
    y = 0 plane, so that on two ranks split there it has one owner), the fixed spheres around
    the electrode's normal through it."""
    a = np.array([R_WEDGED + HMIN, 0.5e-6, 0.0])
    X = [a]
    for k in range(3):
        phi = 2.0 * math.pi * k / 3.0
        u = np.array([math.cos(TILT), math.sin(TILT) * math.cos(phi),
                      math.sin(TILT) * math.sin(phi)])
        X.append(a + u * (R_WEDGED + R_FIXED + PAIR_GAP0))
    return np.array([R_WEDGED, R_FIXED, R_FIXED, R_FIXED]), np.array(X)


def released_wall_gap() -> float:
    """The electrode gap of the wedged sphere once its three pair gaps are at hmin: it moved
    along the normal by delta, |D u - delta e_x| = R_w + R_f + hmin with D the start distance."""
    d0 = R_WEDGED + R_FIXED + PAIR_GAP0
    held = R_WEDGED + R_FIXED + HMIN
    delta = d0 * math.cos(TILT) - math.sqrt(held**2 - (d0 * math.sin(TILT)) ** 2)
    return HMIN + delta


def wedged_deck(solver: str, nsteps: int | str, *, newton: str = "on", extra: str = "",
                system: str | None = None, after: str = "") -> str:
    """The wedged-sphere scene over nsteps steps, thermo and dump every step. `system` replaces
    the data file (a restart), `after` follows the run."""
    text = header("f p p", skin=1e-6, newton=newton,
                  extra="processors 1 * 1" if system is None else "")
    if system is not None:
        text = text.replace("read_data data.txt", system)
    return (text + pair_lines() + "timestep 1e-6\ngroup mobile id 1\n"
            + field_line(efield=(100.0, 0.0, 0.0), zeta=-1e-3, extra="wall xlo 0.0")
            + f"fix int mobile epd/integrate adapt 0.05 1e-12 {DTMAX} deposit contact "
            f"solver {solver} log none {extra}\n"
            + "dump d all custom 1 dump.txt id radius x y z vx vy vz\n"
            + "dump_modify d format float %.17g sort id\n"
            + "thermo_style custom step time dt f_int[5] f_int[6] f_int[8] f_int[9] f_int[12]\n"
            + "thermo_modify format float %.17g\nthermo 1\n"
            + f"run {nsteps}\n" + after)


def write_wedged_data(workdir: Path) -> None:
    R, X = wedged_positions()
    box = ((0.0, 100e-6), (-50e-6, 50e-6), (-50e-6, 50e-6))
    workdir.mkdir(parents=True, exist_ok=True)
    write_sphere_data(workdir / "data.txt", box, R, RHO_P, X, v=np.zeros_like(X))


def wedged_gaps(frame) -> tuple[float, np.ndarray]:
    P = np.c_[frame["x"], frame["y"], frame["z"]]
    R = frame["radius"]
    pairs = np.linalg.norm(P[1:] - P[0], axis=1) - R[0] - R[1:]
    return P[0, 0] - R[0], pairs


@pytest.mark.parametrize("solver, extra", [("minres", ""), ("direct", ""),
                                           ("minres", "cg_tol 1e-4")])
def test_contradictory_sweep_is_not_a_failure(solver, extra, workdir):
    """The wedged sphere: its first sweep's four contacts contradict each other; the sweeps
    release the electrode and the step is not retaken. One step of dtmax (nothing bounds the
    step of a sphere at rest) settles the pairs to hmin (at the pace of the field, in 2 ms) and
    leaves the sphere at the closed-form electrode gap, at rest; every step is dtmax. A loose
    cg_tol (1e-4, met by every solve) does not fail a solve either."""
    write_wedged_data(workdir)
    res = run_lammps(wedged_deck(solver, 6, extra=extra), workdir, timeout=120)
    assert res.returncode == 0 and not res.error_lines, res.error_lines
    th = res.thermo()
    assert np.all(th["f_int[12]"] == 0), th["f_int[12]"]
    assert np.all(th["Dt"] == DTMAX) and np.array_equal(th["Time"], np.arange(7.0) * DTMAX)
    # (what set the step: dtmax, kind 0 and no atom; the release before this one said 7 there,
    # the doubling cap of a retake long above dtmax)
    assert np.all(th["f_int[6]"] == 0) and np.all(th["f_int[5]"] == 0), th["f_int[6]"]
    # the three pairs held, the electrode released (in the predictor pass of the first step:
    # its corrector starts from that active set, one sweep)
    assert np.all(th["f_int[8]"][1:] == 3) and np.all(th["f_int[9]"][1:] == 1), th["f_int[8]"]
    frames = read_dump(workdir / "dump.txt")
    for fr in frames[1:]:
        wall, pairs = wedged_gaps(fr)
        np.testing.assert_allclose(pairs, HMIN, rtol=1e-9)
        assert wall == pytest.approx(released_wall_gap(), rel=1e-9), wall / HMIN
    vel = np.c_[frames[-1]["vx"], frames[-1]["vy"], frames[-1]["vz"]]
    assert np.all(np.isfinite(vel))
    assert np.linalg.norm(vel[0]) < 1e-9 * V_INF, vel[0]
    assert np.all(vel[1:] == 0.0)    # the fixed spheres


DENSE_FIXTURE = (Path(__file__).resolve().parent / "data"
                 / "dense216_minres_contact_step4230.restart")
DENSE_ARGS = ("-var", "deposit", "contact", "-var", "solver", "minres", "-var", "nthermo", "1")


def resumed_deck(name: str, restart: Path, thermo: str, system: str = "") -> str:
    """inputs/in.<name> with its system section (box, atoms) replaced by a restart file (after
    `system`), and `thermo` as its thermo_style columns."""
    text = deck_text(name)
    start = text.index("units           si")
    end = text.index("# ---------------------------------------------------------------- interactions")
    text = (text[:start] + system
            + f"newton ${{newton}}\nread_restart {restart}\ncomm_modify vel yes\n" + text[end:])
    lines = text.splitlines()
    k = next(i for i, line in enumerate(lines) if line.startswith("thermo_style"))
    lines[k:k + 2] = [f"thermo_style custom {thermo}"]
    return "\n".join(lines) + "\n"


def resumed_dense_deck() -> str:
    """in.dense_2k from the dense fixture's restart (216 spheres, all deposited, the deposit
    restructuring), the solver's diagnostics in the thermo output, and `newton` and
    `reproducible` as variables."""
    text = resumed_deck("dense_2k", DENSE_FIXTURE,
                        "step time dt f_integ f_integ[2] f_integ[3] f_integ[6] f_integ[12]",
                        "variable newton index on\nvariable reproducible index no\nunits si\n")
    return text.replace("sleep ${sleep}", "sleep ${sleep} reproducible ${reproducible}", 1)


def test_failed_contact_solve_is_retaken(workdir):
    """The dense deposit with MINRES: steps whose solve stops at the iteration cap above 1e-6
    are retaken shorter; every step taken without exhausting the retakes ends at or below 1e-6;
    the clock follows the step taken (dt / 8^r), the step after a retaken one is capped at
    twice it (limit kind 7); the deposit stays on the electrode, no gap closes below where it
    started, nothing moves faster than the restructuring did."""
    nsteps = 30
    deck = resumed_dense_deck().replace(
        "run             ${maxsteps}",
        "write_dump all custom start.txt id radius x y z vx vy vz modify format float %.17g sort id\n"
        "run             ${maxsteps}")
    res = run_lammps(deck, workdir, timeout=400, args=DENSE_ARGS + ("-var", "maxsteps", str(nsteps)))
    assert res.returncode == 0 and not res.error_lines, res.error_lines
    th = res.thermo()
    retakes = th["f_integ[12]"]
    assert retakes.sum() >= 1, "the scene no longer has a failing solve: regenerate the fixture"
    # (up to 3 retakes; the run keeps the step of its last attempt)
    kept = retakes[1:] < MAX_RETAKES
    assert np.all(th["f_integ[3]"][1:][kept] <= 1e-6), th["f_integ[3]"]
    dt_taken = np.diff(th["Time"])
    expected = th["Dt"][:-1] * 0.125 ** retakes[1:]
    ulps = np.abs(dt_taken - expected) / np.spacing(th["Time"][1:])
    assert ulps.max() <= 4.0, ulps.max()
    after = retakes[1:] > 0
    assert np.all(th["f_integ[6]"][1:][after] == 7), th["f_integ[6]"]
    # (dt_taken from the printed times: to their round-off)
    slack = 8.0 * np.spacing(th["Time"][1:][after])
    assert np.all(th["Dt"][1:][after] <= 2.0 * dt_taken[after] + slack)
    assert np.all(th["f_integ"] == 216), th["f_integ"]
    # No gap ends below where the fixture starts (MINRES holds the constraints to its residual;
    # over the 4,230 steps before, the smallest gap of the deposit drifted to 0.9974 hmin).
    period = (0.0, 6 * DENSE_CELL, 6 * DENSE_CELL)    # the 216-sphere box: 6 cells across y, z
    (start,) = read_dump(workdir / "start.txt")
    (frame,) = read_dump(workdir / "dump.dense_2k.final")
    floors = []
    for fr in (start, frame):
        gaps = min_gaps(np.c_[fr["x"], fr["y"], fr["z"]], fr["radius"], period)
        floors.append(np.minimum(gaps, HMIN))
    assert np.all(floors[1] >= floors[0] * (1 - 1e-5)), (floors[0] / HMIN, floors[1] / HMIN)
    # The deposit restructures just after its last arrival (spheres sliding into hollows under
    # the attraction, up to 10 v_inf at the start): no retaken step launches anything faster
    # (a failed solve kept launched a sphere at 1e4 v_inf in an earlier release).
    speeds = [np.linalg.norm(np.c_[fr["vx"], fr["vy"], fr["vz"]], axis=1) for fr in (start, frame)]
    assert speeds[1].max() <= 2.0 * speeds[0].max(), (speeds[0].max(), speeds[1].max())


def test_retaken_step_is_the_same_on_two_ranks(workdir):
    """With `reproducible yes` (newton off) the dense deposit retakes its failing steps on 1
    and on 2 ranks alike: the failure test reads global numbers only (the solve's residual and
    sweeps), so every rank retakes together, and the runs stay identical."""
    args = DENSE_ARGS + ("-var", "maxsteps", "12", "-var", "newton", "off",
                         "-var", "reproducible", "yes")
    finals = []
    for nprocs in (1, 2):
        wd = workdir / f"np{nprocs}"
        res = run_lammps(resumed_dense_deck(), wd, nprocs=nprocs, timeout=400, args=args)
        assert res.returncode == 0 and not res.error_lines, res.error_lines
        assert res.thermo()["f_integ[12]"].sum() >= 1
        finals.append((wd / "dump.dense_2k.final").read_bytes())
    assert finals[0] == finals[1]


def test_restart_after_retake_continues_exactly(workdir):
    """The steps after a retaken one are capped (the cap doubles per step, f_integ[6] = 7); the
    cap is state of the run that the restart file keeps. The dense deposit stopped (fix halt)
    at the end of its first retaken step, write_restart, 6 more steps in the same LAMMPS run;
    and a new run from that restart file for the same 6 steps: the same steps (1e-9), the first
    one capped in both, and the same time."""
    n2 = 6
    deck = resumed_dense_deck()
    assert "run             ${maxsteps}" in deck
    unbroken = deck.replace(
        "run             ${maxsteps}",
        "variable retaken equal f_integ[12]\n"
        "fix retaken all halt 1 v_retaken > 0 error continue\n"
        "run ${maxsteps}\nunfix retaken\nwrite_restart state.restart\n"
        f"run {n2}")
    args = DENSE_ARGS + ("-var", "maxsteps", "30")
    full = run_lammps(unbroken, workdir / "unbroken", timeout=400, args=args)
    assert full.returncode == 0 and not full.error_lines, full.error_lines
    assert full.thermo(0)["f_integ[12]"][-1] >= 1, "no retake: regenerate the fixture"
    continued = deck.replace(str(DENSE_FIXTURE), str(workdir / "unbroken" / "state.restart"))
    continued = continued.replace("run             ${maxsteps}", f"run {n2}")
    split = run_lammps(continued, workdir / "continued", timeout=400, args=args)
    assert split.returncode == 0 and not split.error_lines, split.error_lines
    tf, ts = full.thermo(1), split.thermo(0)
    assert tf["f_integ[6]"][0] == 7, "the step after the retake is not capped"
    assert np.array_equal(tf["Step"], ts["Step"])
    dev = np.abs(ts["Dt"] / tf["Dt"] - 1.0)
    assert dev.max() <= 1e-9, (ts["Step"][np.argmax(dev)], ts["Dt"], tf["Dt"])
    assert np.array_equal(ts["f_integ[6]"], tf["f_integ[6]"])
    assert abs(ts["Time"][-1] / tf["Time"][-1] - 1.0) <= 1e-12


def resumed_paper_deck() -> str:
    """in.paper_epd from the seed-13 fixture's restart, the solver's diagnostics, retakes
    included, in the thermo output."""
    return resumed_deck("paper_epd", FIXTURE,
                        "step time dt f_integ[2] f_integ[3] f_integ[9] f_integ[12] f_epd[13]")


def test_direct_solve_needs_no_retake(workdir):
    """The same 250 steps with the direct solve (the default of deposit contact): every solve
    ends at round-off (where MINRES stalled at 0.05), steps of more than 100 s are taken, the
    layer stays on the electrode and nothing moves faster than the restructuring."""
    res = run_lammps(resumed_paper_deck(), workdir, timeout=240,
                     args=("-var", "deposit", "contact", "-var", "seed", "13", "-var", "ndump", "0",
                           "-var", "nthermo", "1", "-var", "maxsteps", "250"))
    assert res.returncode == 0 and not res.error_lines, res.error_lines
    th = res.thermo()
    assert th["f_integ[3]"].max() < 1e-10, th["f_integ[3]"].max()
    assert np.all(th["f_epd[13]"] == 100), th["f_epd[13]"].min()
    assert th["Dt"].max() > 100.0, "the step did not grow into the case that failed"
    (frame,) = read_dump(workdir / "dump.paper_epd.final")
    speed = np.linalg.norm(np.c_[frame["vx"], frame["vy"], frame["vz"]], axis=1)
    assert speed.max() < 0.05 * V_INF, speed.max() / V_INF
    gap = frame["x"] - frame["radius"]
    assert np.all(gap < 0.1 * frame["radius"]), (gap / frame["radius"]).max()
