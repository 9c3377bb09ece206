"""Scenes run to full deposition with fix epd/integrate (SI units), as a user runs them.

* in.paper_epd, several seeds: every particle deposits (one log line each), none overlaps
  another or the electrode, frozen particles sit at the gap hmin from what they touched;
* in.paper_epd with deposit contact: every particle ends deposited and at rest on the deposit
  or the electrode (f_integ[11]), no overlap, and the deposit is denser than with freeze (the
  particles roll into the hollows); the same with friction 0.3;
* in.dense_2k reduced to 216 spheres at 10 % solids (250 times the paper's concentration),
  deposit freeze: full deposition, no overlap; deposit contact: every particle deposited within
  7,000 steps (the direct solve of the deposit's contact network), no overlap, speeds bounded;
  deposit contact friction 0.3: full deposition at rest;
* the paper scene's deposition times converge: xfrac 0.01 (the deck's default) within 1e-3 of
  xfrac 0.001.
"""

from __future__ import annotations

import numpy as np
import pytest

from lammps_runner import read_dump, run_lammps
from test_decks import deck_text, read_deposition_log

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


def test_dense_scene_freeze(workdir):
    """in.dense_2k reduced to 6 x 6 x 6 = 216 spheres (R 2-6 um) at 10 % solids, deposit
    freeze: full deposition, no overlap, every particle frozen (v = 0)."""
    run("dense_2k", workdir, nx=6, ny=6, nz=6, nthermo=100000)
    frame, P = final_state(workdir / "dump.dense_2k.final")
    a = 14.6e-6
    check_deposit(workdir, frame, P, "deposition.dense.log", (None, 6 * a, 6 * a))
    assert np.all(np.c_[frame["vx"], frame["vy"], frame["vz"]] == 0.0)


def test_dense_scene_contact_deposits(workdir):
    """The same 216 spheres with deposit contact: every one deposited (f_integ = 216) by step
    7,000 (measured: step 6,250, t = 1,217 s), where the deposit is one network of ~600 held
    contacts (the direct solve; MINRES took 17x the CPU time to get there), none overlapping, and none faster than a few v_inf (they
    slide and roll over the deposit under the field; the rest phase is not part of the test)."""
    res = run("dense_2k", workdir, nx=6, ny=6, nz=6, deposit="contact", maxsteps=7000,
              nthermo=100)
    th = res.thermo()
    assert th["f_integ"][-1] == 216, th["f_integ"][-1]
    assert th["f_integ[8]"].max() >= 400, "too few contacts: not a contact network"
    frame, P = final_state(workdir / "dump.dense_2k.final")
    a = 14.6e-6
    check_deposit(workdir, frame, P, "deposition.dense.log", (None, 6 * a, 6 * a))
    vinf = 8.8541878128e-12 * 78 * 1e-3 * 100 / 1e-3
    speed = np.linalg.norm(np.c_[frame["vx"], frame["vy"], frame["vz"]], axis=1)
    assert speed.max() < 5.0 * vinf, speed.max() / vinf


def test_dense_scene_friction_rests(workdir):
    """The same 216 spheres with deposit contact friction 0.3: full deposition at rest (fix halt
    on f_integ[11] = 216; measured: step 1,404, 8 s). The friction load includes the adhesion
    (1e7 field forces), so a particle sticks where it lands: every one is at the held gap from the
    deposit or the electrode, none overlaps, and none moves faster than the rest criterion
    (1e-3 of v_inf)."""
    res = run("dense_2k", workdir, nx=6, ny=6, nz=6, deposit="contact", friction=0.3,
              maxsteps=20000, nthermo=100)
    assert "Fix halt condition" in res.output    # f_integ[11] = 216
    frame, P = final_state(workdir / "dump.dense_2k.final")
    a = 14.6e-6
    check_deposit(workdir, frame, P, "deposition.dense.log", (None, 6 * a, 6 * a))
    # every particle at the held gap (<= 1.5 hmin) from the electrode or another particle
    R = frame["radius"]
    d = P[:, None, :] - P[None, :, :]
    d[..., 1:] -= 6 * a * np.round(d[..., 1:] / (6 * a))
    gaps = np.linalg.norm(d, axis=2) - (R[:, None] + R[None, :])
    np.fill_diagonal(gaps, np.inf)
    nearest = np.minimum(gaps.min(axis=1), P[:, 0] - R)
    assert nearest.max() <= 1.5 * HMIN * (1 + 1e-6), nearest.max()
    vinf = 8.8541878128e-12 * 78 * 1e-3 * 100 / 1e-3
    speed = np.linalg.norm(np.c_[frame["vx"], frame["vy"], frame["vz"]], axis=1)
    assert speed.max() < 1e-3 * vinf, speed.max() / vinf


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
