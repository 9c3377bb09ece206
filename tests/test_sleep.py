"""fix epd/integrate `sleep N` (deposit contact): a deposited sphere at rest for N steps in a row,
undisturbed, sleeps (fixed, out of the solve); a moving sphere within reach wakes it.

The scene: sphere A (R = 5 um) resting on the electrode xlo, asleep after a few steps; sphere B
(R = 3 um) driven onto it by the field, off its axis, so that it lands on A's shoulder and slides
off it onto the electrode, pushing A aside on the frictionless electrode. A sleeping A that did not
wake would not move. Reference: the same run without sleep.
"""

from __future__ import annotations

import numpy as np
import pytest

from lammps_runner import read_dump, run_lammps, write_sphere_data
from test_decks import deck_text, read_deposition_log
from test_integrate import (HMIN_DEFAULT, RHO_P, field_line, fmt, header, pair_lines, positions,
                            velocities)

HMIN = HMIN_DEFAULT
R = np.array([5e-6, 3e-6])
X = np.array([[R[0] + HMIN, -2e-6, 0.0], [30e-6, 4e-6, 0.0]])    # B 6 um off A's axis
BOX = ((0.0, 100e-6), (-50e-6, 50e-6), (-50e-6, 50e-6))
SLEEP = 5


def fix_line(sleep, extra=""):
    return (f"fix int all epd/integrate adapt 0.05 1e-12 10.0 deposit contact sleep {sleep} "
            f"{extra} log dep.log\n")


def outputs(every):
    return (f"dump d all custom {every} dump.txt id radius x y z vx vy vz f_int\n"
            "dump_modify d format float %.17g sort id\n"
            "thermo_style custom step time dt f_int f_int[10] f_int[11] f_int[13]\n"
            "thermo_modify format float %.17g\nthermo 1\n")


def run_scene(workdir, sleep, *, nprocs=1, newton="on", extra=""):
    """Until both spheres rest on the electrode (fix halt on f_int[11] = 2: deposited and at
    rest; with sleep on f_int[13] = 2: asleep). Returns the run and its frames."""
    write_sphere_data(workdir / "data.txt", BOX, R, RHO_P, X, v=np.zeros_like(X))
    done = "f_int[13]" if sleep else "f_int[11]"
    deck = (header("f p p", skin=1e-6, newton=newton,
                   extra="processors 1 2 1" if nprocs == 2 else "")
            + pair_lines() + "timestep 1e-6\n"
            + field_line(efield=(100.0, 0.0, 0.0), zeta=-1e-3,
                         extra=f"wall xlo 0.0 wall_hmin {fmt(HMIN)}")
            + fix_line(sleep, extra)
            + f"variable done equal {done}\n"
            + "fix halt all halt 10 v_done >= 2 error continue\n"
            + outputs(5) + "run 20000\n")
    res = run_lammps(deck, workdir, nprocs=nprocs)
    assert "Fix halt condition" in res.output, res.output[-2000:]
    return res, read_dump(workdir / "dump.txt")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    return run_scene(tmp_path_factory.mktemp("awake"), 0)


@pytest.fixture(scope="module")
def sleeping(tmp_path_factory):
    return run_scene(tmp_path_factory.mktemp("asleep"), SLEEP)


def test_resting_sphere_sleeps_and_wakes(sleeping):
    """A, deposited at the start, sleeps after SLEEP steps (f_int[13] = 1, its velocity exactly
    zero) while B approaches; B wakes it when it comes within reach; at the end both sleep."""
    res, frames = sleeping
    th = res.thermo()
    asleep, steps = th["f_int[13]"], th["Step"]
    assert asleep[0] == 0 and asleep[-1] == 2
    first = int(np.argmax(asleep == 1))
    assert steps[first] == SLEEP, (steps[first], SLEEP)
    woken = first + int(np.argmax(asleep[first:] == 0))
    assert woken > first, "A never woke"
    assert asleep[first:woken].min() == 1
    # while asleep A does not move at all
    x_a = np.array([positions(fr)[0] for fr in frames])
    ts = np.array([fr["timestep"] for fr in frames])
    quiet = ts < steps[woken]    # frames written before the wake
    assert quiet.sum() >= 2
    assert np.all(x_a[quiet] == x_a[0])
    assert np.all(velocities(frames[int(np.flatnonzero(quiet)[-1])])[0] == 0.0)


def test_sleeping_deposit_ends_as_awake_one(reference, sleeping):
    """B slides off A towards the electrode and pushes A aside (A's end position moves by 0.65 um
    in y, 0.13 R_A): with sleep the end state is that of the run without it (both stopped when
    at rest) to 5e-3 R_B. What separates them is the creep below the rest speed that sleeping
    neglects: B, held on A's side by the adhesion, closes its last nanometres to the electrode
    under the electrode lubrication at (h/R) v_inf, which is "at rest" below h = 1e-3 R, and
    pushes A aside by 1/tan(14.5 deg) = 3.9 times that as it sinks (measured: 7.6 nm, 2.5e-3 R_B).
    A sleeping A that did not wake would stay where it started, 0.65 um away."""
    end_awake = positions(reference[1][-1])
    end_asleep = positions(sleeping[1][-1])
    pushed = abs(end_awake[0, 1] - X[0, 1])
    assert pushed > 0.1 * R[0], pushed
    np.testing.assert_allclose(end_asleep, end_awake, rtol=0, atol=5e-3 * R[1])
    gaps = end_asleep[:, 0] - R
    assert gaps[0] == pytest.approx(HMIN, rel=1e-9)              # A held on the electrode
    assert HMIN <= gaps[1] <= 1e-3 * R[1]                          # B within its creep of it
    assert np.all(velocities(sleeping[1][-1]) == 0.0)


def test_sleep_on_two_ranks(tmp_path, sleeping):
    """A and B on different ranks (processors 1 2 1 cuts at y = 0, A at y = -2 um, B at +4 um):
    A's owner wakes it from B's ghost. 1 and 2 ranks: the same sleep and wake steps and end
    positions to 1e-9 of R."""
    res1, frames1 = sleeping
    res2, frames2 = run_scene(tmp_path, SLEEP, nprocs=2)
    th1, th2 = res1.thermo(), res2.thermo()
    n = min(len(th1["Step"]), len(th2["Step"]))
    np.testing.assert_array_equal(th1["f_int[13]"][:n], th2["f_int[13]"][:n])
    np.testing.assert_allclose(positions(frames2[-1]), positions(frames1[-1]), rtol=0,
                               atol=1e-9 * R.min())


def test_restart_keeps_sleep(tmp_path):
    """The steps at rest travel in restart files: a restart written while A sleeps continues as
    the unbroken run (A still asleep in its first step, the same end to 1e-12)."""
    write_sphere_data(tmp_path / "data.txt", BOX, R, RHO_P, X, v=np.zeros_like(X))
    system = (pair_lines() + "timestep 1e-6\n"
              + field_line(efield=(100.0, 0.0, 0.0), zeta=-1e-3,
                           extra=f"wall xlo 0.0 wall_hmin {fmt(HMIN)}")
              + fix_line(SLEEP))
    whole = (header("f p p", skin=1e-6) + system + outputs(10)
             + "run 20\nwrite_restart state.restart\nrun 200\n")
    run_lammps(whole, tmp_path)
    resumed = ("units si\natom_style sphere\natom_modify map array\nboundary f p p\n"
               "read_restart state.restart\nneighbor 1e-6 bin\nneigh_modify every 1 delay 0 "
               "check yes\ncomm_modify vel yes\n" + system
               + outputs(10).replace("dump.txt", "dump2.txt") + "run 200\n")
    res2 = run_lammps(resumed, tmp_path)
    th = res2.thermo()
    assert th["Step"][0] == 20 and th["f_int[13]"][0] == 1    # asleep at once, not SLEEP later
    assert th["f_int[13]"].min() == 0                              # and woken by B as before
    a, b = read_dump(tmp_path / "dump.txt")[-1], read_dump(tmp_path / "dump2.txt")[-1]
    assert a["timestep"] == b["timestep"] == 220
    np.testing.assert_allclose(positions(b), positions(a), rtol=1e-12, atol=0)


@pytest.mark.parametrize("friction", [0.0, 0.3], ids=["frictionless", "friction"])
def test_paper_scene_deposits_as_without_sleep(friction, tmp_path):
    """inputs/in.paper_epd with deposit contact, sleep 20 against sleep 0: every particle on the
    same partner and every deposition time within 1e-3 relative (the accuracy the scene keeps
    against xfrac ten times smaller; measured 5.7e-4 frictionless, 1.5e-4 with friction 0.3).
    The CPU time with friction: 3.5 s against 6.6 s (16,564 steps against 16,692); frictionless
    4.4 s against 4.9 s."""
    logs = {}
    for sleep in (0, 20):
        wd = tmp_path / f"sleep{sleep}"
        args = ("-var", "deposit", "contact", "-var", "friction", str(friction), "-var", "sleep",
                str(sleep), "-var", "ndump", "0", "-var", "nthermo", "100000")
        res = run_lammps(deck_text("paper_epd"), wd, args=args, timeout=240)
        assert "Fix halt condition" in res.output
        logs[sleep] = read_deposition_log(wd / "deposition.log")
    ref, test = logs[0], logs[20]
    assert set(ref) == set(test) and len(ref) == 100
    assert all(test[k][6] == ref[k][6] for k in ref)
    err = max(abs(test[k][0] / ref[k][0] - 1.0) for k in ref)
    assert err <= 1e-3, err
