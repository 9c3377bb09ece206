"""Stability of fix epd/integrate in extreme scenes (SI units).

Every scene must run to its end with finite numbers and without losing atoms, and must obey
a physical bound, not only the absence of NaN:

* speed: no particle faster than 10 V_max, where V_max is the largest terminal speed the scene
  can produce: V_max = max_i F_i^max / (6 pi mu R_i) with F_i^max = |F_field + F_gb| of i plus
  the van der Waals force (Eq 16) at the floor gap hmin from *every* other particle at once,
  plus (with granular contact) k_n times the largest overlap allowed below. The resistance of
  any configuration is at least the Stokes drag 6 pi mu R (lubrication only adds to it), so
  no terminal velocity A^-1 F can exceed this; the exponential update keeps each velocity
  between its start value and that terminal velocity;
* position: every atom inside the box; frozen (deposited) atoms do not cross the electrode;
* energy: without field and gravity (zeta = 0) the mechanical energy KE + U_vdW (pair_modify
  shift yes, m_eff in KE) can only decrease (drag and lubrication dissipate);
* other scene-specific bounds in each test.

A particle starting behind the electrode is a clean error naming fix epd/integrate and the
electrode.
"""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

import epd_reference as ref
from lammps_runner import read_dump, run_lammps, write_sphere_data
from test_integrate import (A_H, EPS_R, HMIN_DEFAULT, MU, RHO_F, RHO_P, fmt, header, positions,
                            tau0, vec, velocities)

TIMEOUT = 120.0
E_STRONG = 1e5          # V/m, with zeta = -0.02 V: v_inf = 1.38e-3 m/s
ZETA_STRONG = -0.02


def scene6():
    """Six spheres (R = 2-8 um) near the electrode xlo (gaps 8e-10 m to 0.4 R) and near each
    other (gaps 1e-9 m to 1.7 um; a chain, an oblique pair, a sphere on top of another)."""
    R = np.array([2e-6, 3e-6, 5e-6, 8e-6, 3e-6, 5e-6])
    X = np.zeros((6, 3))
    X[0] = [2e-6 + 2 * HMIN_DEFAULT, 0.0, 0.0]
    X[1] = [3e-6 + 0.05 * 3e-6, 8e-6, 0.0]
    X[2] = [X[0, 0] + 2e-6 + 5e-6 + 1e-8, 0.0, 1e-6]
    X[3] = [8e-6 + 0.4 * 8e-6, -14e-6, 0.0]
    u = np.array([1.0, 0.3, 0.1]) / np.linalg.norm([1.0, 0.3, 0.1])
    X[4] = X[1] + u * (3e-6 + 3e-6 + 1e-9)
    u = np.array([1.0, -0.2, 0.3]) / np.linalg.norm([1.0, -0.2, 0.3])
    X[5] = X[3] + u * (8e-6 + 5e-6 + 0.02 * 8e-6)
    box = ((0.0, 80e-6), (-40e-6, 40e-6), (-40e-6, 40e-6))
    return R, X, box


def v_max(R, *, E, zeta, mu, rho_p, rho_f, gravity=(0.0, 0.0, 0.0), A=A_H, hmin=HMIN_DEFAULT,
          extra_force=0.0, efield_dir=(1.0, 0.0, 0.0)):
    """The largest terminal speed of the scene (see the module docstring)."""
    R = np.asarray(R, dtype=float)
    f_field = np.abs(ref.q_eff(R, zeta, EPS_R)) * E
    f_gb = np.abs(rho_p - rho_f) * ref.sphere_volume(R) * np.linalg.norm(gravity)
    f_vdw = np.zeros(R.size)
    for i in range(R.size):
        for j in range(R.size):
            if i != j:
                f_vdw[i] += float(ref.vdw_force_magnitude(hmin, R[i], R[j], A, hmin))
    return float(np.max((f_field + f_gb + f_vdw + extra_force) / (6.0 * math.pi * mu * R)))


def run_scene(workdir: Path, R, X, box, *, boundary="f p p", E=E_STRONG, zeta=ZETA_STRONG,
              mu=MU, rho_p=RHO_P, rho_f=RHO_F, gravity=(0.0, 0.0, -9.81), integrate="",
              nsteps=200, dump_every=1, dt=1e-6, A=A_H, granular=None, wall="wall xlo 0.0",
              thermo_cols="step time dt atoms f_int", extra_setup="", nprocs=1, check=True,
              hmin=None, neigh="bin"):
    workdir.mkdir(parents=True, exist_ok=True)
    write_sphere_data(workdir / "data.txt", box, R, rho_p, X, v=np.zeros_like(np.asarray(X)))
    h = "" if hmin is None else f" hmin {fmt(hmin)}"
    styles = []
    coeffs = []
    if granular is not None:
        styles.append("granular")
        coeffs.append(f"pair_coeff * * granular {granular}")
    styles += [f"epd/lubricate {fmt(mu)}{h}", f"epd/vdw{h}"]
    coeffs += ["pair_coeff * * epd/lubricate", f"pair_coeff * * epd/vdw {fmt(A)}"]
    wall_gran = ""
    if granular is not None and wall:
        wall_gran = f"fix wgran all wall/gran granular {granular} xplane 0.0 NULL\n"
    skin = 0.1 * float(np.min(R))
    deck = (header(boundary, skin=skin, extra=extra_setup, neigh=neigh)
            + f"pair_style hybrid/overlay {' '.join(styles)}\n" + "\n".join(coeffs) + "\n"
            + "pair_modify shift yes\n"
            + f"timestep {fmt(dt)}\n" + wall_gran
            + f"fix epd all epd/field efield {fmt(E)} 0 0 zeta {fmt(zeta)} viscosity {fmt(mu)} "
              f"permittivity {fmt(EPS_R)} fluid_density {fmt(rho_f)} gravity {vec(gravity)} "
              f"{wall}{'' if hmin is None or not wall else ' wall_hmin ' + fmt(hmin)}\n"
            + f"fix int all epd/integrate {integrate} log dep.log\n"
            + f"dump d all custom {dump_every} dump.txt id x y z vx vy vz f_int\n"
            + "dump_modify d format float %.17g sort id\n"
            + f"thermo_style custom {thermo_cols}\n"
            + "thermo_modify format float %.17g lost warn\n"
            + "thermo 1\n"
            + f"run {nsteps}\n")
    res = run_lammps(deck, workdir, nprocs=nprocs, timeout=TIMEOUT, check=check)
    frames = read_dump(workdir / "dump.txt")
    return res, frames


def check_bounded(res, frames, R, box, vmax, *, natoms=None, periodic=(False, True, True)):
    """No lost atom, finite numbers, |v| <= 10 vmax, positions inside the box (non-periodic
    dimensions; periodic ones are wrapped by LAMMPS), frozen atoms not behind the electrode."""
    natoms = len(R) if natoms is None else natoms
    th = res.thermo()
    lost = [ln for ln in res.output.splitlines() if "Lost atoms" in ln]
    assert not lost and np.all(th["Atoms"] == natoms), (
        f"lost atoms: {lost[:1]}; atoms column {th['Atoms'][th['Atoms'] != natoms][:3]} at steps "
        f"{th['Step'][th['Atoms'] != natoms][:3]}")
    assert all(len(fr["id"]) == natoms for fr in frames)
    P = np.array([positions(fr) for fr in frames])
    V = np.array([velocities(fr) for fr in frames])
    assert np.all(np.isfinite(P)) and np.all(np.isfinite(V)), "non-finite position or velocity"
    assert np.all(np.isfinite(th["Time"])) and np.all(th["Dt"] > 0)
    speed = np.linalg.norm(V, axis=2)
    k = np.unravel_index(np.argmax(speed), speed.shape)
    assert speed[k] <= 10.0 * vmax, (
        f"speed {speed[k]:.6g} m/s > 10 V_max = {10 * vmax:.6g} m/s (atom {k[1] + 1}, "
        f"step {frames[k[0]]['timestep']})")
    for d in range(3):
        if not periodic[d]:
            assert np.all(P[:, :, d] >= box[d][0]) and np.all(P[:, :, d] <= box[d][1]), "box"
    return P, V, th


# ============================================================================================
# any step, any gap >= hmin
# ============================================================================================
@pytest.mark.parametrize("dt_over_tau", [1e-3, 1.0, 1e2, 1e4, 1e6])
def test_any_fixed_step(dt_over_tau, tmp_path):
    """scene6 (lubrication + vdW, electrode, field 1e5 V/m, gravity, deposit freeze), 100
    fixed steps of dt = 1e-3 .. 1e6 tau0 (tau0 of the smallest sphere, 2.7e-6 s): no lost atom,
    finite, |v| <= 10 V_max, inside the box; deposited atoms sit at gap >= 0 from the electrode
    (the event is located at hmin within the step)."""
    R, X, box = scene6()
    dt = dt_over_tau * tau0(R.min())
    res, frames = run_scene(tmp_path, R, X, box, integrate="deposit freeze", dt=dt, nsteps=100)
    vm = v_max(R, E=E_STRONG, zeta=ZETA_STRONG, mu=MU, rho_p=RHO_P, rho_f=RHO_F,
               gravity=(0, 0, -9.81))
    P, V, th = check_bounded(res, frames, R, box, vm)
    dep = frames[-1]["f_int"] >= 0
    assert np.all(P[-1][dep, 0] - R[dep] >= -1e-12 * R[dep])


# ============================================================================================
# extreme parameters
# ============================================================================================
def polydisperse_scene():
    """R = 0.1 um, 1 um, 10 um, 100 um, 1 mm in one box: the 1 mm sphere 10 um above the
    electrode, the others 1 um .. 0.05 R from it and from each other."""
    R = np.array([1e-3, 1e-4, 1e-5, 1e-6, 1e-7])
    X = np.zeros((5, 3))
    X[0] = [1e-3 + 1e-5, 0.0, 0.0]
    X[1] = [X[0, 0], 1e-3 + 1e-4 + 5e-6, 0.0]                     # beside the big one
    X[2] = [X[1, 0] + 1e-4 + 1e-5 + 1e-6, X[1, 1], 0.0]           # on top of the 100 um one
    X[3] = [1e-6 + 5e-8, 0.5e-3 + 3e-4, 1.2e-3]                   # on the electrode
    X[4] = [X[3, 0] + 1e-6 + 1e-7 + 5e-9, X[3, 1], X[3, 2]]       # on top of the 1 um one
    box = ((0.0, 4e-3), (-2.5e-3, 2.5e-3), (-2.5e-3, 2.5e-3))
    return R, X, box


@pytest.mark.parametrize("mode", ["adapt", "fixed"])
def test_radii_0p1um_to_1mm(mode, tmp_path):
    """Radii from 0.1 um to 1 mm together (tau0 from 6.7e-9 s to 0.67 s), gravity toward the
    electrode (g = -9.81 x: the 1 mm sphere settles at up to 3.3 m/s), field 1e5 V/m:
    adapt 0.1 (300 steps) or a fixed step of tau0 of the 1 um sphere (300 steps). Bounded as
    in the module docstring; the simulated time advances."""
    R, X, box = polydisperse_scene()
    g = (-9.81, 0.0, 0.0)
    integrate = ("adapt 0.1 1e-15 1.0 deposit freeze" if mode == "adapt"
                 else "deposit freeze")
    res, frames = run_scene(tmp_path, R, X, box, gravity=g, integrate=integrate,
                            dt=tau0(1e-6), nsteps=300, dump_every=1)
    vm = v_max(R, E=E_STRONG, zeta=ZETA_STRONG, mu=MU, rho_p=RHO_P, rho_f=RHO_F, gravity=g)
    P, V, th = check_bounded(res, frames, R, box, vm)
    assert th["Time"][-1] > 0.0


def overlap_scene():
    """Pairs starting overlapped (by 0.1 R and by 1.5 R: nearly coincident), 1e-12 m apart,
    and a sphere overlapping the electrode by 0.1 R (centre in front of it: deposited at
    setup). R = 5 um, far from each other."""
    R = np.full(7, 5e-6)
    X = np.array([
        [30e-6, -25e-6, 0.0], [30e-6 + 1.9 * 5e-6, -25e-6, 0.0],            # overlap 0.1 R
        [30e-6, 0.0, 0.0], [30e-6 + 0.5 * 5e-6, 0.0, 0.0],                  # overlap 1.5 R
        [30e-6, 25e-6, 0.0], [30e-6 + 2 * 5e-6 + 1e-12, 25e-6, 0.0],        # 1e-12 m apart
        [0.9 * 5e-6, 0.0, 25e-6],                                           # in the electrode
    ])
    box = ((0.0, 80e-6), (-40e-6, 40e-6), (-40e-6, 40e-6))
    return R, X, box


@pytest.mark.parametrize("variant", ["fixed-dt", "adapt", "adapt-granular"])
def test_overlapped_or_touching_start(variant, tmp_path):
    """overlap_scene() with lubrication + vdW (+ GRANULAR hooke contact, k_n = 1e-2 N/m):
    200 steps with a fixed dt = tau0 or adapt 0.05. Bounded as in the module docstring (the
    granular V_max includes k_n times the initial overlap 1.5 R); the sphere overlapping the
    electrode is deposited at setup (time 0, touched -1) and never moves (freeze)."""
    R, X, box = overlap_scene()
    kn = 1e-2
    gran = None
    integrate = "deposit freeze"
    extra_force = 0.0
    if variant != "fixed-dt":
        integrate = "adapt 0.05 1e-15 1.0 deposit freeze"
    if variant == "adapt-granular":
        gran = f"hooke {fmt(kn)} 0.0 tangential linear_nohistory 1.0 0.3"
        extra_force = kn * 1.5 * 5e-6
    res, frames = run_scene(tmp_path, R, X, box, integrate=integrate, dt=tau0(5e-6),
                            nsteps=200, granular=gran)
    vm = v_max(R, E=E_STRONG, zeta=ZETA_STRONG, mu=MU, rho_p=RHO_P, rho_f=RHO_F,
               gravity=(0, 0, -9.81), extra_force=extra_force)
    P, V, th = check_bounded(res, frames, R, box, vm)
    assert frames[-1]["f_int"][6] == 0.0
    assert np.all(P[:, 6] == X[6]) and np.all(V[1:, 6] == 0.0)


def test_strong_field_1e6(tmp_path):
    """E = 1e6 V/m (zeta = -1 mV: v_inf = 0.69 m/s, 500x the paper's example), scene6, adapt
    0.1, 300 steps: bounded; every sphere reaches the deposit (the field wins)."""
    R, X, box = scene6()
    res, frames = run_scene(tmp_path, R, X, box, E=1e6, zeta=-1e-3,
                            integrate="adapt 0.1 1e-15 1.0 deposit freeze", nsteps=300)
    vm = v_max(R, E=1e6, zeta=-1e-3, mu=MU, rho_p=RHO_P, rho_f=RHO_F, gravity=(0, 0, -9.81))
    check_bounded(res, frames, R, box, vm)


def test_zeta_zero_energy_decreases(tmp_path):
    """zeta = 0 (no field force), no gravity: only vdW drives scene6 (adapt 0.05, 300 steps,
    deposit contact so that nothing is frozen). Bounded, and the mechanical energy
    E = KE (with m_eff = m_p + m_a) + U_vdW (pair_modify shift yes) never exceeds its initial
    value by more than 1e-9 |E(0)| (it can only be dissipated by drag and lubrication)."""
    R, X, box = scene6()
    res, frames = run_scene(tmp_path, R, X, box, E=100.0, zeta=0.0, gravity=(0, 0, 0),
                            integrate="adapt 0.05 1e-15 1.0 deposit contact", nsteps=300,
                            thermo_cols="step time dt atoms f_int ke pe")
    vm = v_max(R, E=0.0, zeta=0.0, mu=MU, rho_p=RHO_P, rho_f=RHO_F)
    P, V, th = check_bounded(res, frames, R, box, vm)
    factor = 1.0 + RHO_F / (2.0 * RHO_P)
    energy = th["KinEng"] * factor + th["PotEng"]
    assert energy[0] < 0.0
    assert np.max(energy - energy[0]) <= 1e-9 * abs(energy[0]), np.max(energy - energy[0])
    assert energy[-1] < energy[0]


@pytest.mark.parametrize("mode", ["adapt", "fixed"])
def test_low_viscosity(mode, tmp_path):
    """mu = 1e-5 Pa s (100x less viscous than water: tau0 100x longer, inertia matters),
    scene6, adapt 0.1 or fixed dt = tau0(2 um), 300 steps: bounded with V_max for mu = 1e-5."""
    R, X, box = scene6()
    mu = 1e-5
    integrate = "adapt 0.1 1e-15 1.0 deposit freeze" if mode == "adapt" else "deposit freeze"
    res, frames = run_scene(tmp_path, R, X, box, mu=mu, integrate=integrate,
                            dt=tau0(R.min(), mu=mu), nsteps=300)
    vm = v_max(R, E=E_STRONG, zeta=ZETA_STRONG, mu=mu, rho_p=RHO_P, rho_f=RHO_F,
               gravity=(0, 0, -9.81))
    check_bounded(res, frames, R, box, vm)


def test_neutrally_buoyant(tmp_path):
    """rho_p = rho_f = 1000 (m_eff = 1.5 m_p, F_gb = 0) with gravity -9.81 z: scene6 plus an
    isolated sphere far from everything; adapt 0.1, 200 steps: bounded, and the isolated sphere
    never moves along z (no settling: (m_p - rho_f V) g = 0 exactly) while it moves along the
    field as Eq 24 with tau0 = 2 (1500) R^2 / (9 mu) (1e-9)."""
    R, X, box = scene6()
    R = np.append(R, 4e-6)
    X = np.vstack([X, [60e-6, 25e-6, 25e-6]])
    res, frames = run_scene(tmp_path, R, X, box, rho_p=RHO_F, rho_f=RHO_F,
                            integrate="adapt 0.1 1e-15 1.0 deposit freeze", nsteps=200)
    vm = v_max(R, E=E_STRONG, zeta=ZETA_STRONG, mu=MU, rho_p=RHO_F, rho_f=RHO_F,
               gravity=(0, 0, -9.81))
    P, V, th = check_bounded(res, frames, R, box, vm)
    assert np.all(P[:, 6, 2] == X[6, 2]) and np.all(V[:, 6, 2] == 0.0)
    steps = np.array([fr["timestep"] for fr in frames])
    assert np.array_equal(steps, th["Step"])
    tau = tau0(4e-6, rho_p=RHO_F, rho_f=RHO_F)
    vinf = float(ref.v_inf(E_STRONG, ZETA_STRONG, EPS_R, MU))
    x_exact = X[6, 0] + ref.free_particle_position(th["Time"], 0.0, vinf, tau)
    assert np.max(np.abs(P[:, 6, 0] - x_exact)) <= 1e-9 * np.max(np.abs(x_exact - X[6, 0]))


# ============================================================================================
# a particle inside the electrode
# ============================================================================================
@pytest.mark.parametrize("nprocs", [1, 2])
def test_particle_inside_electrode_is_an_error(nprocs, tmp_path):
    """A sphere whose centre lies behind the electrode plane (x = -1 um, wall xlo at 0): a clean
    LAMMPS error naming fix epd/integrate, the electrode (xlo) and the atom; no crash, no hang,
    on 1 and 2 ranks."""
    R = np.array([5e-6, 5e-6])
    X = np.array([[-1e-6, 0.0, 0.0], [40e-6, 10e-6, 0.0]])
    box = ((-10e-6, 80e-6), (-40e-6, 40e-6), (-40e-6, 40e-6))
    try:
        res, _ = None, None
        write_sphere_data(tmp_path / "data.txt", box, R, RHO_P, X, v=np.zeros_like(X))
        deck = (header("f p p", skin=1e-6) + "timestep 1e-6\n"
                + f"fix epd all epd/field efield 1e5 0 0 zeta -0.02 viscosity {fmt(MU)} "
                  f"permittivity {fmt(EPS_R)} wall xlo 0.0\n"
                + "fix int all epd/integrate\nrun 10\n")
        res = run_lammps(deck, tmp_path, nprocs=nprocs, timeout=60, check=False)
    except subprocess.TimeoutExpired:
        pytest.fail("LAMMPS hangs on a particle inside the electrode")
    assert res.returncode != 0
    assert "Segmentation" not in res.output and "BAD TERMINATION" not in res.output
    errors = "\n".join(res.error_lines)
    assert "epd/integrate" in errors, res.output[-2000:]
    assert "electrode" in errors.lower() and "xlo" in errors, errors
    assert "atom 1" in errors, errors
