"""A step whose contact solve fails is retaken shorter (fix epd/integrate with adapt).

The regression scene: `inputs/in.paper_epd -var seed 13 -var deposit contact` in its rest phase
(every particle deposited in one monolayer on the electrode, the layer coarsening under the van
der Waals attraction), at step 44,500 (t = 2.75e6 s). About 190 steps later the adaptive step
grows to 357 s; in that step a held sphere is pulled by an uncancelled attraction of 1e-7 N
(1e7 times the field force) along its contacts, the active set that its displacement opens and
closes contradicts itself, MINRES stalls at its cap, and the solve's result launched a 43-um
sphere off the electrode (46 um in one step, against the field) and set dozens of others
sliding at 0.5-1.9 v_inf; in the full run the step then fell to dtmin and LAMMPS lost atoms.
The step is now retaken 8 times shorter, and the clock follows the step taken. That is with
`solver minres`; the direct solve (`solver auto` with deposit contact) solves the same steps
to round-off (an active set that still cycles is retaken as before).

The fixture is the restart file that `inputs/in.paper_epd -var seed 13 -var deposit contact`
writes at step 44,500 with `restart 500` added before its `run` (each restart write reneighbours
and so changes the round-off of the run: the file is that run's).

Since the active-set rules of the release that stopped deposits flying apart (a sweep that closes
a contact releases none; the contacts a step closed are released first; fast captures start
held; touching pairs settle at the pace of their atoms; the held gaps' drift bounds the step),
no solve of this scene fails any more: seed 13 with `solver minres` runs to full deposition and
rest in 24,101 steps and 33 s with no retake (it took 74-100 s before), and seeds 1-6 likewise.
The three tests that need a failing solve are expected to fail (strict: they fail the suite the
day the scene retakes again) until a new regression scene with a failing solve is found.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lammps_runner import read_dump, run_lammps
from test_decks import V_INF as PAPER_V_INF, deck_text

FIXTURE = Path(__file__).resolve().parent / "data" / "paper_seed13_contact_step44500.restart"
V_INF = abs(PAPER_V_INF)    # Eq 3 with the decks' parameters (m/s)
NO_FAILING_SOLVE = pytest.mark.xfail(
    strict=True, reason="the regression scene has no failing solve since the active-set rules "
    "of the release that stopped deposits flying apart: a new scene is needed")


def resumed_paper_deck() -> str:
    """in.paper_epd with its system section (box, atoms) replaced by the fixture's restart,
    and the solver's diagnostics, retakes included, in the thermo output."""
    text = deck_text("paper_epd")
    start = text.index("units           si")
    end = text.index("# ---------------------------------------------------------------- interactions")
    text = text[:start] + f"newton ${{newton}}\nread_restart {FIXTURE}\ncomm_modify vel yes\n" + text[end:]
    lines = text.splitlines()
    k = next(i for i, line in enumerate(lines) if line.startswith("thermo_style"))
    lines[k:k + 2] = ["thermo_style custom step time dt f_integ[2] f_integ[3] f_integ[9] "
                      "f_integ[12] f_epd[13]"]
    return "\n".join(lines) + "\n"


@NO_FAILING_SOLVE
def test_failed_contact_solve_is_retaken(workdir):
    # (500 steps: the first failing solve that a cycling active set no longer causes, see the
    # contacts' `released`, comes at step 44,690)
    res = run_lammps(resumed_paper_deck(), workdir, timeout=400,
                     args=("-var", "deposit", "contact", "-var", "seed", "13", "-var", "ndump", "0",
                           "-var", "nthermo", "1", "-var", "maxsteps", "500",
                           "-var", "solver", "minres"))
    assert res.returncode == 0 and not res.error_lines, res.error_lines
    th = res.thermo()
    retakes = th["f_integ[12]"]
    assert retakes.sum() >= 1, "the scene no longer has a failing solve: regenerate the fixture"
    # The clock: a step retaken r times lasted dt / 8^r, dt the step chosen before it.
    dt_taken = np.diff(th["Time"])
    expected = th["Dt"][:-1] * 0.125 ** retakes[1:]
    # (to the round-off of the times printed, 2.7e6 s to 17 digits)
    ulps = np.abs(dt_taken - expected) / np.spacing(th["Time"][1:])
    assert ulps.max() <= 4.0, ulps.max()
    # Every particle stays in the monolayer on the electrode, restructuring slowly.
    assert np.all(th["f_epd[13]"] == 100), th["f_epd[13]"].min()
    (frame,) = read_dump(workdir / "dump.paper_epd.final")
    speed = np.linalg.norm(np.c_[frame["vx"], frame["vy"], frame["vz"]], axis=1)
    assert speed.max() < 0.05 * V_INF, speed.max() / V_INF
    gap = frame["x"] - frame["radius"]
    assert np.all(gap < 0.1 * frame["radius"]), (gap / frame["radius"]).max()


@NO_FAILING_SOLVE
def test_retaken_step_is_the_same_on_two_ranks(workdir):
    """With `reproducible yes` (newton off) the same scene retakes its first failing step on 1
    and on 2 ranks alike: the failure test reads global numbers only (the solve's residual and
    sweeps), so every rank retakes together, and the runs stay identical."""
    args = ("-var", "deposit", "contact", "-var", "seed", "13", "-var", "ndump", "0",
            "-var", "nthermo", "1", "-var", "maxsteps", "500", "-var", "newton", "off",
            "-var", "reproducible", "yes", "-var", "solver", "minres")
    finals = []
    for nprocs in (1, 2):
        wd = workdir / f"np{nprocs}"
        res = run_lammps(resumed_paper_deck(), wd, nprocs=nprocs, timeout=400, args=args)
        assert res.returncode == 0 and not res.error_lines, res.error_lines
        assert res.thermo()["f_integ[12]"].sum() >= 1
        finals.append((wd / "dump.paper_epd.final").read_bytes())
    assert finals[0] == finals[1]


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


@NO_FAILING_SOLVE
def test_restart_after_retake_continues_exactly(workdir):
    """The steps after a retaken one are capped (the cap doubles per step, f_integ[6] = 7); the
    cap is state of the run that the restart file keeps. The retake case with `solver minres`,
    stopped (fix halt) at the end of the first step whose next step the cap limits (after its
    first retaken step), write_restart, 10 more steps in the same LAMMPS run; and a new run from
    that restart file for the same 10 steps: the same steps (1e-9), the first one capped in
    both, and the same time."""
    n2 = 10
    args = ("-var", "deposit", "contact", "-var", "seed", "13", "-var", "ndump", "0",
            "-var", "nthermo", "1", "-var", "maxsteps", "500", "-var", "solver", "minres")
    deck = resumed_paper_deck().replace("f_integ[12]", "f_integ[6] f_integ[12]", 1)
    assert "run             ${maxsteps}" in deck
    unbroken = deck.replace(
        "run             ${maxsteps}",
        "variable capped equal f_integ[6]\n"
        "fix retaken all halt 1 v_capped == 7 error continue\n"
        "run ${maxsteps}\nunfix retaken\nwrite_restart state.restart\n"
        f"run {n2}")
    full = run_lammps(unbroken, workdir / "unbroken", timeout=400, args=args)
    assert full.returncode == 0 and not full.error_lines, full.error_lines
    assert full.thermo(0)["f_integ[12]"].max() >= 1, "no retake: regenerate the fixture"
    continued = deck.replace(str(FIXTURE), str(workdir / "unbroken" / "state.restart"))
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
