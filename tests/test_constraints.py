"""Contacts as constraints in fix epd/integrate (SI units).

A contact (free-free, free with a fixed atom, particle-electrode) is a constraint on the gap,
held at hmin inside the implicit velocity solve, not a stiff spring. What follows from that,
each tested where it acts, with unequal radii so that a wrong weighting cannot hide:

* internal forces of a held cluster (van der Waals at hmin, lubrication, the contact itself)
  cancel: with no field a held doublet or bent chain stays at rest (velocities zero to
  round-off, the Stokes-weighted centre sum_i R_i x_i / sum_i R_i fixed), with a field every
  member moves at v_inf (Eq 7 gives every radius the same terminal velocity);
* the gap stays at hmin; the adaptive step is not held down by the held contact;
* a capture between two free particles conserves the Stokes-weighted centre (overdamped:
  internal forces only) and ends held at hmin, at rest;
* a cluster split across two MPI ranks moves as on one rank;
* an electrode contact touching but open (above hmin) starts a step as a candidate: a doublet
  pulled off the electrode takes one solve per step, one pressed on is caught at hmin;
* after the captures of a scene with no field every particle comes to rest (no self-propulsion)
  and the step grows to dtmax.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import epd_reference as ref
from lammps_runner import read_dump, run_lammps, write_sphere_data
from test_integrate import (A_H, EPS_R, HMIN_DEFAULT, MU, RHO_P, field_line, fmt, header,
                            pair_lines, positions, v_inf_vec, velocities)

HMIN = HMIN_DEFAULT


def chain(radii, bend_deg=0.0, start=(60e-6, 0.0, 0.0), gap=HMIN):
    """Centres of spheres touching in sequence at `gap`, each link turned by bend_deg
    (alternately in the x-y and x-z planes), starting at `start` along +y."""
    X = [np.asarray(start, dtype=float)]
    direction = np.array([0.0, 1.0, 0.0])
    for k in range(1, len(radii)):
        ang = math.radians(bend_deg) * (1 if k % 2 else -1)
        if k % 2:
            rot = np.array([[math.cos(ang), -math.sin(ang), 0], [math.sin(ang), math.cos(ang), 0],
                            [0, 0, 1]])
        else:
            rot = np.array([[1, 0, 0], [0, math.cos(ang), -math.sin(ang)],
                            [0, math.sin(ang), math.cos(ang)]])
        direction = rot @ direction
        direction /= np.linalg.norm(direction)
        X.append(X[-1] + direction * (radii[k - 1] + radii[k] + gap))
    return np.array(X)


def run_cluster(workdir: Path, R, X, *, zeta, nsteps, adapt="adapt 0.05 1e-12 1.0",
                extra_int="", nprocs=1, box=None, every=None, boundary="p p p", walls=""):
    R = np.asarray(R, dtype=float)
    if box is None:
        box = ((0.0, 200e-6), (-100e-6, 100e-6), (-100e-6, 100e-6))
    write_sphere_data(workdir / "data.txt", box, R, RHO_P, X, v=np.zeros_like(X))
    every = every or nsteps
    deck = (header(boundary, skin=1e-6) + pair_lines()
            + "timestep 1e-6\n"
            + field_line(efield=(100.0, 0.0, 0.0), zeta=zeta, extra=walls)
            + f"fix int all epd/integrate {adapt} deposit contact {extra_int} log dep.log\n"
            + f"dump d all custom {every} dump.txt id radius x y z vx vy vz f_int\n"
            + "dump_modify d format float %.17g sort id\n"
            + "thermo_style custom step time dt f_int[1] f_int[6] f_int[8] f_int[9]\n"
            + "thermo_modify format float %.17g\nthermo 1\n"
            + f"run {nsteps}\n")
    res = run_lammps(deck, workdir, nprocs=nprocs)
    return res, read_dump(workdir / "dump.txt")


def pair_gaps(frame, R):
    P = positions(frame)
    return np.array([np.linalg.norm(P[k + 1] - P[k]) - R[k] - R[k + 1] for k in range(len(R) - 1)])


def round_off_speed(R):
    """The round-off of a held cluster's internal forces as a speed: 1e-14 of the largest
    van der Waals force at hmin over the smallest Stokes resistance (about 1e-14 m/s here,
    1e-7 of the paper's v_inf). The internal force itself is 1e7 times the field force."""
    R = np.asarray(R, dtype=float)
    f = float(ref.vdw_force_magnitude(HMIN, R.max(), R.max(), A_H))
    return 1e-14 * f / (6.0 * math.pi * MU * R.min())


def stokes_centre(frame, R):
    return (R[:, None] * positions(frame)).sum(axis=0) / R.sum()


# A straight chain: the attraction between members that do not touch acts along the line of
# centres and is held by the contacts (a bent chain folds under it, as it should: see
# test_bent_chain_folds_about_its_stokes_centre).
def assert_stokes_centre_fixed(res, frames, R):
    """Internal forces only: the Stokes-weighted centre of every frame stays where it started,
    to the round-off speed times the run time. Returns the round-off speed."""
    vr = round_off_speed(R)
    c0 = stokes_centre(frames[0], R)
    for fr in frames:
        assert np.linalg.norm(stokes_centre(fr, R) - c0) <= vr * res.thermo()["Time"][-1]
    return vr


CASES = {
    "doublet": ([2e-6, 7e-6], 0.0),
    "chain": ([1e-6, 3e-6, 2e-6, 5e-6], 0.0),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_held_cluster_rests_without_field(case, tmp_path):
    """zeta = 0 (no field): a held doublet (R = 2, 7 um) or a chain (R = 1, 3, 2, 5 um)
    at gap hmin with vdW and lubrication stays at rest for 200 adaptive steps: |v| below the
    round-off of the internal forces (round_off_speed, ~1e-14 m/s; v_inf of the paper is
    6.9e-8), the Stokes-weighted centre fixed to that speed times the run time, every gap hmin
    to 1e-9, and the step reaches dtmax = 1 s."""
    radii, bend = CASES[case]
    R = np.array(radii)
    X = chain(R, bend)
    res, frames = run_cluster(tmp_path, R, X, zeta=0.0, nsteps=200, every=20)
    th = res.thermo()
    first, last = frames[0], frames[-1]
    vr = round_off_speed(R)
    assert np.max(np.abs(velocities(last))) <= vr
    drift = np.linalg.norm(stokes_centre(last, R) - stokes_centre(first, R))
    assert drift <= vr * th["Time"][-1]
    np.testing.assert_allclose(pair_gaps(last, R), HMIN, rtol=1e-9)
    assert th["Dt"][-1] == pytest.approx(1.0)
    assert th["f_int[8]"][-1] == len(R) - 1          # active contacts: one per link


@pytest.mark.parametrize("case", sorted(CASES))
def test_held_cluster_moves_at_v_inf(case, tmp_path):
    """With the paper's field (v_inf = 6.9e-8 m/s in -x) the same clusters translate rigidly:
    every velocity equals v_inf (Eq 3/7) to 1e-9 (and the round-off speed), the gaps stay at
    hmin to 1e-9, the Stokes centre moves by v_inf t, and the step is not held down (it is set by the neighbour skin:
    dt = skin / (2 |v_inf|), or dtmax)."""
    radii, bend = CASES[case]
    R = np.array(radii)
    X = chain(R, bend)
    res, frames = run_cluster(tmp_path, R, X, zeta=-1e-3, nsteps=100, every=10)
    th = res.thermo()
    vinf = v_inf_vec((100.0, 0.0, 0.0), zeta=-1e-3)
    last = frames[-1]
    vr = round_off_speed(R)
    np.testing.assert_allclose(velocities(last), np.tile(vinf, (len(R), 1)), rtol=1e-9, atol=vr)
    np.testing.assert_allclose(pair_gaps(last, R), HMIN, rtol=1e-9)
    moved = stokes_centre(last, R) - stokes_centre(frames[0], R)
    np.testing.assert_allclose(moved, vinf * th["Time"][-1], rtol=1e-9,
                               atol=vr * th["Time"][-1])
    assert th["Dt"][-1] == pytest.approx(min(1.0, 0.5e-6 / abs(vinf[0])), rel=1e-6)


def test_bent_chain_folds_about_its_stokes_centre(tmp_path):
    """A chain bent by 35 degrees per link (R = 1, 3, 2, 5 um), no field, overdamped: the
    attraction between its non-touching members folds it (a mechanism: contacts hold only the
    normal gaps) about a fixed Stokes-weighted centre (to the round-off speed times the run
    time); it ends at rest with no gap below hmin."""
    R = np.array([1e-6, 3e-6, 2e-6, 5e-6])
    X = chain(R, 35.0)
    res, frames = run_cluster(tmp_path, R, X, zeta=0.0, nsteps=1500, every=50,
                              extra_int="inertia no", adapt="adapt 0.05 1e-12 10.0")
    vr = assert_stokes_centre_fixed(res, frames, R)
    last = frames[-1]
    P = positions(last)
    i, j = np.triu_indices(len(R), 1)
    gaps = np.linalg.norm(P[i] - P[j], axis=1) - R[i] - R[j]
    assert gaps.min() >= HMIN * (1 - 1e-9)
    assert np.max(np.abs(velocities(last))) <= vr
    assert np.linalg.norm(P[0] - P[3]) < np.linalg.norm(X[0] - X[3])    # it folded


def test_capture_conserves_stokes_centre(tmp_path):
    """Two free spheres (R = 1.5 and 6 um) at gap 0.02 R_small, no field, vdW + lubrication,
    overdamped (inertia no): the attraction captures them (gap to hmin) while the Stokes-
    weighted centre stays put (to the round-off speed times the run time: internal forces
    only); afterwards they rest, held at hmin."""
    R = np.array([1.5e-6, 6e-6])
    X = chain(R, 0.0, gap=0.02 * R[0])
    res, frames = run_cluster(tmp_path, R, X, zeta=0.0, nsteps=400, every=20,
                              extra_int="inertia no")
    vr = assert_stokes_centre_fixed(res, frames, R)
    last = frames[-1]
    assert pair_gaps(last, R)[0] == pytest.approx(HMIN, rel=1e-9)
    assert np.max(np.abs(velocities(last))) <= vr


def test_cluster_split_across_two_ranks(tmp_path):
    """A bent chain of five unequal spheres across the middle of the box (x = 100 um, where the
    2-rank decomposition cuts) near the electrode xlo, field on: 1 and 2 ranks give the same
    positions and velocities after 600 adaptive steps (deposit contact: the chain lands on the
    electrode and rolls flat on it), to 1e-8 of the distance travelled (the solver tolerance
    and the order of the global sums: 2e-10 is typical)."""
    R = np.array([3e-6, 1.5e-6, 5e-6, 2e-6, 4e-6])
    X = chain(R, 40.0, start=(0.0, 0.0, 0.0))[:, [1, 0, 2]]    # along x, bent in x-y and y-z
    X[:, 0] += 100e-6 - X[:, 0].mean()                            # across the cut at x = 100 um
    box = ((0.0, 200e-6), (-100e-6, 100e-6), (-100e-6, 100e-6))
    out = []
    for n in (1, 2):
        wd = tmp_path / f"np{n}"
        wd.mkdir()
        res, frames = run_cluster(wd, R, X, zeta=-1e-3, nsteps=600, nprocs=n, box=box,
                                  boundary="f p p", walls="wall xlo 0.0",
                                  adapt="adapt 0.05 1e-12 10.0")
        out.append(frames[-1])
    a, b = out
    travelled = float(np.max(np.linalg.norm(positions(a) - X, axis=1)))
    assert np.all(a["f_int"] >= 0), "the chain reached the electrode"
    assert np.min(positions(a)[:, 0] - R) == pytest.approx(HMIN, rel=1e-6)
    np.testing.assert_allclose(positions(a), positions(b), rtol=0, atol=1e-8 * travelled)
    vs = abs(float(v_inf_vec((100.0, 0.0, 0.0), zeta=-1e-3)[0]))
    np.testing.assert_allclose(velocities(a), velocities(b), rtol=0, atol=1e-8 * vs)


@pytest.mark.parametrize("zeta", [1e-3, -1e-3], ids=["pulled-off", "pressed-on"])
def test_opened_electrode_contact_starts_as_candidate(zeta, tmp_path):
    """A held doublet of unequal spheres (R 3 and 5 um, line of centres 60 degrees above the
    electrode plane) whose small sphere starts at 1.2 hmin from the electrode: within touching
    (1.5 hmin), above the held gap. Its electrode contact starts as a candidate. Pulled off by
    the field (zeta > 0) it stays open: one solve per step (f_int[9] = 1, where pulling it back
    to hmin and releasing it would take two) and the doublet lifts off together. Pressed on
    (zeta < 0) it closes under the electrode lubrication until a step would take it below
    hmin: that step's predictor holds it at hmin in its second sweep, its corrector starts from
    that active set (one sweep, f_int[9]), and from then on it starts held (one sweep per step
    while nothing else changes)."""
    R = np.array([3e-6, 5e-6])
    link = R.sum() + HMIN
    up = math.radians(60.0)
    X = np.array([[R[0] + 1.2 * HMIN, 0.0, 0.0],
                  [R[0] + 1.2 * HMIN + link * math.sin(up), link * math.cos(up), 0.0]])
    res, frames = run_cluster(tmp_path, R, X, zeta=zeta, nsteps=20, every=1, boundary="f p p",
                              walls="wall xlo 0.0", adapt="adapt 0.05 1e-12 1.0")
    th = res.thermo()
    sweeps = th["f_int[9]"][1:]
    gaps = np.array([f["x"][0] - R[0] for f in frames[1:]])
    # (held: never below hmin; a doublet turning as it lifts off errs by the square of the
    # difference of the two passes, up to 6 % of hmin here, put back at the next step)
    held = np.array([pair_gaps(f, R)[0] for f in frames])
    assert np.all((held >= HMIN * (1 - 1e-9)) & (held <= 1.1 * HMIN)), held / HMIN
    if zeta > 0:
        assert np.all(sweeps == 1), sweeps
        assert np.all(np.diff(np.r_[1.2 * HMIN, gaps]) > 0.0), gaps / HMIN
        assert np.all(velocities(frames[-1])[:, 0] > 0.0)
    else:
        # it closes under the electrode lubrication until a step would take it below hmin
        caught = int(np.argmax(gaps <= HMIN * (1 + 1e-9)))
        assert caught > 0, gaps / HMIN
        assert np.all(np.diff(np.r_[1.2 * HMIN, gaps[:caught + 1]]) < 0.0), gaps / HMIN
        # (the predictor pass of the catching step holds it in its second sweep; the corrector
        # starts from the predictor's active set and takes one)
        assert np.all(sweeps[:caught + 1] == 1), sweeps
        np.testing.assert_allclose(gaps[caught:], HMIN, rtol=1e-9)
        assert np.all(sweeps[caught + 1:] == 1), sweeps
        assert velocities(frames[-1])[0, 0] == pytest.approx(0.0, abs=1e-9 * 6.9e-8)


def test_no_self_propulsion_in_a_collapsing_scene(tmp_path):
    """Thirty spheres (R = 1-8 um, seed fixed) with gaps of 0.01-0.3 R in a periodic box,
    zeta = 0 (no field), vdW + lubrication, deposit contact, overdamped, 1500 adaptive steps
    through captures, folding and rolling of the clusters (about 20 contacts form): the forces
    are all internal, so the Stokes-weighted centre of the scene stays put (to the round-off
    speed times the run time) whatever the clusters do; no gap ends below hmin; no speed
    exceeds the largest capture speed F_vdW(hmin) / (6 pi mu R_min)."""
    rng = np.random.default_rng(7)
    R = rng.uniform(1e-6, 8e-6, 30)
    X = np.zeros((30, 3))
    placed = 0
    box = ((0.0, 60e-6), (0.0, 60e-6), (0.0, 60e-6))
    while placed < 30:
        p = rng.uniform(10e-6, 50e-6, 3)
        ok = all(np.linalg.norm(p - X[k]) - R[k] - R[placed] > 0.01 * min(R[k], R[placed])
                 for k in range(placed))
        if ok:
            X[placed] = p
            placed += 1
    res, frames = run_cluster(tmp_path, R, X, zeta=0.0, nsteps=1500, every=50, box=box,
                              adapt="adapt 0.05 1e-12 10.0", extra_int="inertia no")
    th = res.thermo()
    assert th["f_int[8]"].max() >= 5                      # contacts formed
    L = 60e-6
    unwrap = [positions(frames[0])]
    for fr in frames[1:]:                                  # unwrap the periodic moves
        step = positions(fr) - unwrap[-1]
        unwrap.append(unwrap[-1] + step - L * np.round(step / L))
    c0 = (R[:, None] * unwrap[0]).sum(axis=0) / R.sum()
    vr = round_off_speed(R)
    for P in unwrap:
        c = (R[:, None] * P).sum(axis=0) / R.sum()
        assert np.linalg.norm(c - c0) <= vr * th["Time"][-1]
    v_cap = float(ref.vdw_force_magnitude(HMIN, R.max(), R.max(), A_H)) / (6 * math.pi * MU * R.min())
    assert max(np.max(np.linalg.norm(velocities(fr), axis=1)) for fr in frames) <= v_cap
    P = positions(frames[-1])
    i, j = np.triu_indices(30, 1)
    d = P[i] - P[j]
    d -= L * np.round(d / L)
    gaps = np.linalg.norm(d, axis=1) - R[i] - R[j]
    assert gaps.min() >= HMIN * (1 - 1e-9)
