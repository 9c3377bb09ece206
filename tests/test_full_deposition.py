"""Scenes run to full deposition with fix epd/integrate (SI units), as a user runs them.

* in.paper_epd, several seeds: every particle deposits (one log line each), none overlaps
  another or the electrode, frozen particles sit at the gap hmin from what they touched;
* in.paper_epd with deposit contact: every particle ends deposited and at rest on the deposit
  or the electrode (f_integ[11]), no overlap, and the deposit is denser than with freeze (the
  particles roll into the hollows); the same with friction 0.3;
* in.dense_2k reduced to 216 spheres at 10 % solids (250 times the paper's concentration),
  deposit freeze: full deposition, no overlap; deposit contact, frictionless and with friction
  0.3: full deposition at rest (the direct solve of the deposit's contact network), every
  particle held, no overlap; restructuring packs denser than freeze, friction looser;
* the paper scene's deposition times converge: xfrac 0.01 (the deck's default) within 1e-3 of
  xfrac 0.001.
"""

from __future__ import annotations

import numpy as np
import pytest

from lammps_runner import read_dump, run_lammps
from test_decks import V_INF as PAPER_V_INF, deck_text, read_deposition_log

HMIN = 4e-10


def run(name, workdir, **variables):
    args = []
    for key, value in variables.items():
        args += ["-var", key, str(value)]
    res = run_lammps(deck_text(name), workdir, args=tuple(args), timeout=240)
    assert res.returncode == 0 and not res.error_lines, res.error_lines
    return res


def final_state(path):
    (frame,) = read_dump(path)
    P = np.c_[frame["x"], frame["y"], frame["z"]]
    return frame, P


def min_gaps(P, R, period):
    """Smallest pair gap (minimum image in the periodic y, z) and smallest electrode gap."""
    i, j = np.triu_indices(len(R), 1)
    d = P[i] - P[j]
    for k in (1, 2):
        d[:, k] -= period[k] * np.round(d[:, k] / period[k])
    gaps = np.linalg.norm(d, axis=1) - (R[i] + R[j])
    return gaps.min(), (P[:, 0] - R).min()


def check_deposit(workdir, frame, P, log_name, period):
    R = frame["radius"]
    dep = read_deposition_log(workdir / log_name)
    assert len(dep) == len(R), "one log line per particle"
    assert np.all(frame["f_integ"] >= 0.0)
    pair_gap, wall_gap = min_gaps(P, R, period)
    # within the solver's tolerance on large contact networks (1e-3 hmin = 4e-13 m)
    assert pair_gap >= HMIN * (1 - 1e-3), pair_gap
    assert wall_gap >= HMIN * (1 - 1e-3), wall_gap
    return dep


def packing_fraction(P, R, area):
    """Solids fraction of the deposit: the volume of the spheres over the area times the height
    of the centres' envelope (max x + R)."""
    return float(np.sum(4.0 / 3.0 * np.pi * R ** 3) / (area * np.max(P[:, 0] + R)))


@pytest.mark.parametrize("seed", [2, 7, 13])
def test_paper_scene_seeds_deposit_fully(seed, workdir):
    """in.paper_epd (100 particles, R 1-50 um), seeds 2, 7 and 13 (seed 2 stalled before the
    contacts were constraints): full deposition, no overlap; every particle frozen on the
    electrode sits at x = R + hmin."""
    run("paper_epd", workdir, seed=seed, ndump=0, nthermo=100000)
    frame, P = final_state(workdir / "dump.paper_epd.final")
    dep = check_deposit(workdir, frame, P, "deposition.log", (None, 1e-3, 1e-3))
    on_wall = [k for k, e in dep.items() if e[6] == -1]
    assert on_wall
    for k in on_wall:
        idx = np.flatnonzero(frame["id"] == k)[0]
        assert P[idx, 0] - frame["radius"][idx] == pytest.approx(HMIN, rel=1e-6)


def test_paper_scene_contact_rests_denser(workdir):
    """in.paper_epd with deposit contact: every particle deposited and at rest (f_integ[11] =
    100 at the end), no overlap, and the deposit packs denser than with deposit freeze of the
    same scene."""
    res = run("paper_epd", workdir, deposit="contact", ndump=0, nthermo=100000)
    th = res.thermo()
    frame, P = final_state(workdir / "dump.paper_epd.final")
    check_deposit(workdir, frame, P, "deposition.log", (None, 1e-3, 1e-3))
    assert "Fix halt condition" in res.output
    phi_contact = packing_fraction(P, frame["radius"], 1e-6)
    frozen = workdir / "freeze"
    run("paper_epd", frozen, ndump=0, nthermo=100000)
    f2, P2 = final_state(frozen / "dump.paper_epd.final")
    phi_freeze = packing_fraction(P2, f2["radius"], 1e-6)
    assert phi_contact > phi_freeze, (phi_contact, phi_freeze)
    assert th["Step"].size >= 1


def test_paper_scene_friction_rests(workdir):
    """in.paper_epd with deposit contact friction 0.3: every particle deposited and at rest, no
    overlap. With the direct solve this scene used to stall at t = 6,424 s with 21 deposited:
    a sphere sticking to a neighbour on the electrode has an electrode contact at zero load,
    whose multiplier's sign is round-off; it was released and closed in turn until the 40-sweep
    cap, every step then failed and was retaken at 1e-9 s. A contact released once in a step now
    stays active if the step closes it again."""
    res = run("paper_epd", workdir, deposit="contact", friction=0.3, ndump=0, nthermo=100000)
    frame, P = final_state(workdir / "dump.paper_epd.final")
    check_deposit(workdir, frame, P, "deposition.log", (None, 1e-3, 1e-3))
    assert "Fix halt condition" in res.output


DENSE_CELL = 14.6e-6    # lattice spacing of in.dense_2k; the 216-sphere box is 6 cells wide
V_INF = abs(PAPER_V_INF)    # Eq 3 with the decks' parameters (m/s)


@pytest.fixture(scope="module")
def dense_scene(tmp_path_factory):
    """in.dense_2k reduced to 6 x 6 x 6 = 216 spheres (R 2-6 um) at 10 % solids (250 times the
    paper's concentration), run to its end (fix halt: every particle deposited and at rest) in
    one mode: freeze, contact, friction (contact with friction 0.3) or friction_sleep (and sleep
    20); each run once per module.
    Returns its workdir, the run, the final frame and the centres."""
    runs = {}

    def get(mode):
        if mode not in runs:
            wd = tmp_path_factory.mktemp(f"dense_{mode}")
            options = {"deposit": "freeze" if mode == "freeze" else "contact",
                       "friction": 0.3 if mode.startswith("friction") else 0.0,
                       "sleep": 20 if mode.endswith("sleep") else 0}
            # (contact: every step's active contacts, see test_dense_scene_contact_rests_denser)
            nthermo = 1 if mode == "contact" else 100
            res = run("dense_2k", wd, nx=6, ny=6, nz=6, maxsteps=30000, nthermo=nthermo, **options)
            assert "Fix halt condition" in res.output    # f_integ[11] = 216
            frame, P = final_state(wd / "dump.dense_2k.final")
            side = 6 * DENSE_CELL
            check_deposit(wd, frame, P, "deposition.dense.log", (None, side, side))
            runs[mode] = (res, frame, P)
        return runs[mode]

    return get


def dense_packing(frame, P):
    return packing_fraction(P, frame["radius"], (6 * DENSE_CELL) ** 2)


def assert_held_at_rest(frame, P):
    """Every particle at the held gap (<= 1.5 hmin) from the electrode or another particle (the
    minimum image in y, z), and none faster than the rest criterion, 1e-3 of v_inf."""
    R, side = frame["radius"], 6 * DENSE_CELL
    d = P[:, None, :] - P[None, :, :]
    d[..., 1:] -= side * np.round(d[..., 1:] / side)
    gaps = np.linalg.norm(d, axis=2) - (R[:, None] + R[None, :])
    np.fill_diagonal(gaps, np.inf)
    nearest = np.minimum(gaps.min(axis=1), P[:, 0] - R)
    assert nearest.max() <= 1.5 * HMIN * (1 + 1e-6), nearest.max()
    speed = np.linalg.norm(np.c_[frame["vx"], frame["vy"], frame["vz"]], axis=1)
    assert speed.max() < 1e-3 * V_INF, speed.max() / V_INF


def test_dense_scene_freeze(dense_scene):
    """Deposit freeze: full deposition, no overlap, every particle frozen (v = 0)."""
    _, frame, P = dense_scene("freeze")
    assert np.all(np.c_[frame["vx"], frame["vy"], frame["vz"]] == 0.0)


def test_dense_scene_contact_rests_denser(dense_scene):
    """Deposit contact: full deposition and rest (measured: all 216 deposited by step 4,000,
    t = 1,304 s, all at rest at step 10,768, t = 3.1e3 s, 124 s CPU on a loaded machine; solids
    fraction 0.336), where the deposit is one network of ~630 held contacts that restructures
    under the field (the direct solve; MINRES took 17x the CPU time to deposit it). Every
    particle held, none overlapping, at rest, and the deposit denser than with freeze; and it
    never flies apart: no step loses a quarter of its active contacts (the previous release lost
    up to 87 % of them in one step of microseconds, seven times, its atoms thrown up to 1.6 um at
    up to 1e4 v_inf; this one loses at most 27 of ~600). Before a touching electrode contact whose
    gap had opened started a step as a candidate, the rest phase was never reached (none of the
    216 at rest at t = 5,460 s, 28,400 steps): such a contact (12 of them in the deposit at
    t = 1.1e3 s) was pulled back to hmin and released again in every step."""
    res, frame, P = dense_scene("contact")
    active = res.thermo()["f_integ[8]"]
    assert active[-1] >= 400, "too few contacts: not a contact network"
    before, after = active[:-1], active[1:]
    lost = (before - after) / np.maximum(before, 1.0)
    worst = int(np.argmax(np.where(before >= 100, lost, 0.0)))
    assert lost[worst] < 0.25 or before[worst] < 100, (
        f"the deposit flew apart: {before[worst]:.0f} -> {after[worst]:.0f} active contacts "
        f"in one step (thermo row {worst + 1})")
    assert_held_at_rest(frame, P)
    _, f_freeze, P_freeze = dense_scene("freeze")
    assert dense_packing(frame, P) > dense_packing(f_freeze, P_freeze)


def test_dense_scene_friction_rests(dense_scene):
    """Deposit contact friction 0.3: full deposition at rest (measured: step 1,404, 8 s). The
    friction load includes the adhesion (1e7 field forces), so a particle sticks where it
    lands (hit-and-stick): every one held, none overlapping, at rest, and the deposit looser
    than the frictionless one, which restructures."""
    _, frame, P = dense_scene("friction")
    assert_held_at_rest(frame, P)
    _, f_contact, P_contact = dense_scene("contact")
    assert dense_packing(frame, P) < dense_packing(f_contact, P_contact)


def test_dense_scene_friction_sleeps(dense_scene):
    """Friction 0.3 with sleep 20: the particles stick where they land and sleep (out of the
    solve) until a moving particle comes within reach. Full deposition at rest, every particle
    held, none overlapping, most of them asleep at the end, fewer active contacts in the last solve
    than without sleep (measured: at rest at step 1,378 in 1.4 s, 151 of 216 asleep and 37 active
    contacts at step 1,200; without sleep 1,404 steps in 4.1 s, 215 contacts at its end), and the
    same deposit as without sleep: the packing fraction to 1 % (measured: 0.1429 both)."""
    res, frame, P = dense_scene("friction_sleep")
    assert_held_at_rest(frame, P)
    th = res.thermo()
    assert th["f_integ[13]"][-1] >= 0.8 * len(P)
    res_awake, f_awake, P_awake = dense_scene("friction")
    assert th["f_integ[8]"][-1] < 0.5 * res_awake.thermo()["f_integ[8]"][-1]
    assert dense_packing(frame, P) == pytest.approx(dense_packing(f_awake, P_awake), rel=1e-2)


def test_paper_scene_converges_in_xfrac(workdir):
    """in.paper_epd at its default xfrac 0.01 against xfrac 0.001: every deposition time within
    1e-3 relative (measured 5.5e-4, median 3e-5), every particle on the same partner."""
    logs = {}
    for xfrac in (0.01, 0.001):
        wd = workdir / f"xfrac{xfrac:g}"
        run("paper_epd", wd, xfrac=xfrac, ndump=0, nthermo=100000)
        logs[xfrac] = read_deposition_log(wd / "deposition.log")
    test, ref = logs[0.01], logs[0.001]
    assert set(test) == set(ref) and len(ref) == 100
    err = max(abs(test[k][0] / ref[k][0] - 1.0) for k in ref)
    assert err <= 1e-3, err
    assert all(test[k][6] == ref[k][6] for k in ref)
