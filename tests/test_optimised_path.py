"""The optimised pair loop of the epd pair styles (PairEPDGapBase::compute_pairs: force on i
summed in registers, the cut-off test inlined) against plain reference paths, on a 1,000-particle
random polydisperse configuration with random velocities:

- forces: the per-atom sums of the styles' own per-pair path (`single()`, through
  `compute pair/local fx fy fz`) and the numpy reference (tests/epd_reference.py), newton on and
  off, to 1e-10 relative;
- a 100-step nve/sphere trajectory against velocity Verlet in numpy with the reference forces
  (lubrication at the half-step velocities, as nve/sphere computes them), to 1e-10.
"""

from __future__ import annotations

import numpy as np
import pytest

import epd_reference as ref
from lammps_runner import read_dump, run_lammps, write_sphere_data

N_SIDE = 10                 # 10^3 = 1,000 particles on a jittered lattice
SPACING = 20e-6             # lattice spacing (m); radii 2-9 um: no overlap, many pairs in reach
MU, A_H, HMIN = 1e-3, 5e-20, 4e-10
DT, NSTEPS = 1e-8, 100
RHO = 2500.0
RTOL = 1e-10
BOX = ((0.0, N_SIDE * SPACING),) * 3


def configuration(seed=9):
    rng = np.random.default_rng(seed)
    g = (np.arange(N_SIDE) + 0.5) * SPACING
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    x += rng.uniform(-1.5e-6, 1.5e-6, x.shape)
    R = rng.uniform(2e-6, 9e-6, len(x))
    v = rng.normal(0.0, 1e-3, x.shape)
    return x, R, v


def candidate_pairs(x, R):
    """i < j pairs within reach of the Eq 20 cut-off plus a margin (the positions barely move)."""
    i, j = np.triu_indices(len(x), 1)
    d = np.linalg.norm(x[i] - x[j], axis=1)
    keep = d <= R[i] + R[j] + np.maximum(R[i], R[j]) + 1e-6
    return i[keep], j[keep]


def reference_forces(x, v, R, pairs):
    """Per-atom lubrication + van der Waals forces and a per-atom rounding scale."""
    i, j = pairs
    fij = (ref.lubrication_pair_force(x[i], x[j], v[i], v[j], R[i], R[j], MU, hmin=HMIN)
           + ref.vdw_pair_force(x[i], x[j], R[i], R[j], A_H, hmin=HMIN))
    f = np.zeros_like(x)
    np.add.at(f, i, fij)
    np.add.at(f, j, -fij)
    scale = np.zeros(len(x))
    mag = np.linalg.norm(fij, axis=1)
    np.add.at(scale, i, mag)
    np.add.at(scale, j, mag)
    return f, 1e-13 * scale


def deck(newton, body):
    return f"""units si
atom_style sphere
atom_modify map array
boundary f f f
newton {newton}
comm_modify vel yes
read_data data.txt
neighbor 1e-6 bin
neigh_modify every 1 delay 0 check yes
pair_style hybrid/overlay epd/lubricate {MU} hmin {HMIN} epd/vdw hmin {HMIN}
pair_coeff * * epd/lubricate
pair_coeff * * epd/vdw {A_H}
timestep {DT}
{body}"""


def columns(frame, names):
    return np.column_stack([frame[n] for n in names])


@pytest.fixture(scope="module")
def case():
    x, R, v = configuration()
    return x, R, v, candidate_pairs(x, R)


@pytest.mark.parametrize("newton", ["on", "off"])
def test_forces_match_single_and_reference(workdir, case, newton):
    x, R, v, pairs = case
    write_sphere_data(workdir / "data.txt", BOX, R, RHO, x, v)
    body = """compute pl all pair/local fx fy fz
compute pp all property/local patom1 patom2
dump d all custom 1 dump.txt id x y z vx vy vz fx fy fz
dump_modify d format float %.17g sort id
dump l all local 1 pairs.txt c_pp[1] c_pp[2] c_pl[1] c_pl[2] c_pl[3]
dump_modify l format float %.17g
run 0
"""
    run_lammps(deck(newton, body), workdir)
    frame = read_dump(workdir / "dump.txt")[0]
    f_lmp = columns(frame, ["fx", "fy", "fz"])
    f_ref, scale = reference_forces(columns(frame, ["x", "y", "z"]),
                                    columns(frame, ["vx", "vy", "vz"]), R, pairs)
    # The plain per-pair path: single() of each pair, summed per atom here.
    rows = np.loadtxt(workdir / "pairs.txt", skiprows=9, ndmin=2)
    f_single = np.zeros_like(f_lmp)
    a, b = rows[:, 0].astype(int) - 1, rows[:, 1].astype(int) - 1
    np.add.at(f_single, a, rows[:, 2:5])
    np.add.at(f_single, b, -rows[:, 2:5])
    assert np.count_nonzero(np.linalg.norm(f_ref, axis=1)) > 600    # most atoms interact
    for other, what in ((f_single, "single()"), (f_ref, "numpy reference")):
        err = np.linalg.norm(f_lmp - other, axis=1)
        tol = RTOL * np.linalg.norm(other, axis=1) + scale
        assert np.all(err <= tol), (what, int(np.sum(err > tol)), float(np.max(err / tol)))


def test_trajectory_matches_reference(workdir, case):
    x0, R, v0, pairs = case
    write_sphere_data(workdir / "data.txt", BOX, R, RHO, x0, v0)
    body = f"""fix nve all nve/sphere
dump d all custom {NSTEPS} dump.txt id x y z vx vy vz
dump_modify d format float %.17g sort id
run {NSTEPS}
"""
    run_lammps(deck("on", body), workdir)
    last = read_dump(workdir / "dump.txt")[-1]
    assert last["timestep"] == NSTEPS
    # Velocity Verlet as nve/sphere: v += dt/2 f/m; x += dt v; f(x, v); v += dt/2 f/m.
    m = RHO * 4.0 / 3.0 * np.pi * R ** 3
    x, v = x0.copy(), v0.copy()
    f, _ = reference_forces(x, v, R, pairs)
    for _ in range(NSTEPS):
        v = v + 0.5 * DT * f / m[:, None]
        x = x + DT * v
        f, _ = reference_forces(x, v, R, pairs)
        v = v + 0.5 * DT * f / m[:, None]
    x_lmp = columns(last, ["x", "y", "z"])
    v_lmp = columns(last, ["vx", "vy", "vz"])
    # displacements and velocities of the 100 steps, relative (plus the rounding of x itself,
    # one ulp of |x| per step)
    dx = np.linalg.norm(x_lmp - x, axis=1) / (RTOL * np.linalg.norm(x - x0, axis=1)
                                               + NSTEPS * 2.3e-16 * np.linalg.norm(x, axis=1))
    dv = np.linalg.norm(v_lmp - v, axis=1) / (RTOL * np.linalg.norm(v, axis=1))
    assert np.max(dx) <= 1.0 and np.max(dv) <= 1.0, (float(np.max(dx)), float(np.max(dv)))
    assert np.max(np.linalg.norm(v - v0, axis=1) / np.linalg.norm(v0, axis=1)) > 1e-6
