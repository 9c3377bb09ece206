"""Brownian motion of fix epd/integrate with the configuration-dependent resistance (SI units).

The scheme (docs/fix_epd_integrate.rst, src-plugin/core/epd_brownian.h): a random force with
the covariance 2 kT R(x_n)/dt of the resistance at the step's start (Stokes, electrode
lubrication, pair lubrication: one deviate per atom and axis plus one per lubricated pair),
held over the step, with the resistances re-evaluated at the midpoint (Fixman's scheme: the
drift kT div M comes out of it), and contacts that do not adhere reflecting. Each property is
tested where it acts, with statistics and their error stated:

* no potential, two electrodes 6 um apart, 400 spheres of 1 um: the density of centres within
  0.2 R of an electrode equals the bulk's within 5 % (the drift-free scheme gives about 30x) at a
  fixed step of 0.2 and 1 times the Brownian step bound (0.1 R)^2/(2D), with and without
  inertia, and with `adapt`, whose step stays at that bound (it does not shrink near the walls);
  the mean-square displacement parallel to the walls gives D = kT/(6 pi mu R) within 3 %;
* the normal diffusivity at h = 0.1 R is D (1 + R/h)^-1 within 5 % (short-time MSD);
* two free spheres (R = 1 and 2 um) with pair lubrication in a small periodic box (where a
  sphere also meets its partner's periodic image): the gap distribution is the free-volume one
  within 5 %; at h = 0.1 R1 their relative diffusivity along the line of centres is
  kT/(gamma_r + beta(h)) and that of their Stokes-weighted centre kT/(gamma_1 + gamma_2) (a
  wrong split of the pair noise between unequal spheres would show in one of them); the noise
  is the same on 1 and 2 MPI ranks;
* a doublet held by van der Waals adhesion (R = 1 and 2 um) diffuses as one body, with
  kT/(gamma_1 + gamma_2), its gap held at hmin;
* deposition of 1 um spheres under a weak field (Peclet 0.3): the mean deposition time is the
  closed-form mean first passage, and the distribution at the default step control is that of
  a run with xfrac ten times smaller, within the statistical error.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import epd_reference as ref
from lammps_runner import read_dump, write_sphere_data
from test_integrate import (A_H, EPS_R, HMIN_DEFAULT, KB, MU, RHO_P, fmt, header, pair_lines,
                            read_deposition_log, run)

T = 298.0
KT = KB * T
R1, R2 = 1.0e-6, 2.0e-6
HMIN = HMIN_DEFAULT


def gamma(R):
    return 6.0 * math.pi * MU * R


def diffusivity(R):
    return KT / gamma(R)


def brownian_bound(R, xfrac=0.01):
    """The step bound of the scheme: sqrt(2 D dt) = sqrt(xfrac) R."""
    return xfrac * R * R / (2.0 * diffusivity(R))


def field_fix(walls="", efield=(0.0, 0.0, 0.0), zeta=0.0) -> str:
    return (f"fix epd all epd/field efield {' '.join(fmt(e) for e in efield)} zeta {fmt(zeta)} "
            f"viscosity {fmt(MU)} permittivity {fmt(EPS_R)} fluid_density 1000 {walls}\n")


def dump(every, cols, name="dump.txt") -> str:
    return (f"dump d all custom {every} {name} {cols}\n"
            "dump_modify d format float %.17g sort id\n")


def block_mean(values, nblocks=10):
    """Mean of a time series and its standard error from nblocks consecutive blocks."""
    values = np.asarray(values, dtype=float)
    n = len(values) // nblocks
    blocks = np.array([values[k * n:(k + 1) * n].mean() for k in range(nblocks)])
    return blocks.mean(), blocks.std(ddof=1) / math.sqrt(nblocks)


# ============================================================================================
# 1. next to the electrodes
# ============================================================================================
SLAB_L = 6.0e-6     # electrodes at x = 0 and x = 6 um
SLAB_W = 20.0e-6    # periodic in y and z
SLAB_N = 400


def slab_run(workdir: Path, nsteps, every, dt=None, adapt="", inertia="yes", n=SLAB_N, x0=None,
             seed=4711):
    """Free spheres of R1 between two electrodes (electrode lubrication on, no pair style, no
    field), deposit contact, fix wall/reflect on the centres at the gap hmin."""
    workdir.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(1)
    if x0 is None:
        x0 = rng.uniform(R1 + HMIN, SLAB_L - R1 - HMIN, n)
    X = np.column_stack([x0, rng.uniform(0, SLAB_W, n), rng.uniform(0, SLAB_W, n)])
    write_sphere_data(workdir / "data.txt", ((0.0, SLAB_L), (0.0, SLAB_W), (0.0, SLAB_W)),
                      np.full(n, R1), RHO_P, X, v=np.zeros((n, 3)))
    deck = (header("f p p") + f"timestep {fmt(dt or 0.2 * brownian_bound(R1))}\n"
            + field_fix(f"wall xlo 0.0 wall xhi {fmt(SLAB_L)}")
            + f"fix int all epd/integrate deposit contact temperature {fmt(T)} seed {seed} "
              f"inertia {inertia} {adapt}\n"
            + f"fix refl all wall/reflect xlo {fmt(R1 + HMIN)} xhi {fmt(SLAB_L - R1 - HMIN)}\n"
            + dump(every, "id x yu zu")
            + "thermo_style custom step time dt f_int[1] f_int[6]\n"
              "thermo_modify format float %.17g\n"
              f"thermo {every}\nrun {nsteps}\n")
    res = run(deck, workdir)
    frames = read_dump(workdir / "dump.txt")
    x = np.array([f["x"] for f in frames])
    yz = np.array([np.stack([f["yu"], f["zu"]], 1) for f in frames])
    return x, yz, res.thermo()


def wall_density_ratio(x):
    """Density of centres within 0.2 R of an electrode over that in the middle (gap > 1.3 R,
    beyond the electrode lubrication's cut-off at h = R), per frame."""
    h = np.minimum(x - R1, SLAB_L - R1 - x)
    near = (h < 0.2 * R1).mean(axis=1) / (0.2 * R1 - HMIN)
    middle = (h > 1.3 * R1).mean(axis=1) / (0.5 * SLAB_L - R1 - HMIN - 1.3 * R1)
    return near / middle


@pytest.mark.parametrize("case", ["fixed-0.2", "fixed-1", "fixed-1-overdamped", "adapt"])
def test_wall_density_is_uniform(case, tmp_path):
    """Uniform density between the electrodes (no potential), within 5 %. The drift-free
    update piles the spheres onto the electrodes (density ~ 1/D(h) = 1 + R/h, ~30x in 0.2 R);
    a statistical error above 2 % would make the test weak, so it is checked too.
    fixed-0.2: 100,000 steps of 0.2 bound; the others 20,000 steps (450 s, about 40 times the
    time to diffuse over 0.2 R next to an electrode)."""
    bound = brownian_bound(R1)
    if case == "fixed-0.2":
        x, _, thermo = slab_run(tmp_path, 100000, 100, dt=0.2 * bound)
    elif case == "adapt":
        x, _, thermo = slab_run(tmp_path, 20000, 20, adapt="adapt 0.01 1e-9 1.0")
        # the step is the Brownian bound throughout (kind 6), not shrunk near the electrodes
        np.testing.assert_allclose(thermo["Dt"][1:], bound, rtol=1e-5)    # LAMMPS boltz: 1e-6 off
        assert np.all(thermo["f_int[6]"][1:] == 6)
    else:
        inertia = "no" if case.endswith("overdamped") else "yes"
        x, _, thermo = slab_run(tmp_path, 20000, 20, dt=bound, inertia=inertia)
    ratio, err = block_mean(wall_density_ratio(x[1:]))
    print(f"{case}: density near the electrodes / middle = {ratio:.4f} +- {err:.4f}")
    assert err <= 0.02
    assert abs(ratio - 1.0) <= 0.05, (ratio, err)


def test_parallel_diffusivity_next_to_walls(tmp_path):
    """Mean-square displacement parallel to the electrodes (all spheres; the electrode
    lubrication resists normal motion only): D = kT/(6 pi mu R) within 3 %; statistical error
    sqrt(2/n) = 0.2 %."""
    bound = brownian_bound(R1)
    _, yz, _ = slab_run(tmp_path, 4000, 20, dt=bound)
    lag = 20 * bound
    d = np.diff(yz, axis=0)
    ratio = np.mean(d**2) / (2.0 * diffusivity(R1) * lag)
    assert abs(ratio - 1.0) <= 0.03, ratio


def test_normal_diffusivity_at_h_01R(tmp_path):
    """10,000 spheres at h = 0.1 R from the electrode xlo, 10 steps of 2.5e-4 s (the r.m.s.
    normal displacement is 0.01 R): the variance of the normal displacement is
    2 D (1 + R/h)^-1 t within 5 % (statistical error sqrt(2/n) = 1.4 %), the parallel one 2 D t;
    the drift kT dM/dh points away from the electrode."""
    h0 = 0.1 * R1
    n, nsteps, dt = 10000, 10, 2.5e-4
    x, yz, _ = slab_run(tmp_path, nsteps, nsteps, dt=dt, n=n, x0=np.full(n, R1 + h0))
    t = nsteps * dt
    dx = x[-1] - x[0]
    d_normal = diffusivity(R1) / (1.0 + R1 / h0)
    ratio_n = np.var(dx) / (2.0 * d_normal * t)
    assert abs(ratio_n - 1.0) <= 0.05, ratio_n
    ratio_t = np.var(yz[-1] - yz[0], axis=0) / (2.0 * diffusivity(R1) * t)
    assert np.all(np.abs(ratio_t - 1.0) <= 0.05), ratio_t
    assert np.mean(dx) > 0.0


# ============================================================================================
# 2. two free spheres with pair lubrication
# ============================================================================================
PAIR_BOX = 8.0e-6    # periodic: the contact distance is 3 um, lubrication reaches 5 um


@pytest.mark.parametrize("xfrac,seed", [(0.05, 11)])
def test_pair_gap_distribution_is_free_volume(xfrac, seed, tmp_path):
    """R = 1 and 2 um, epd/lubricate, no van der Waals, in a periodic cube of 8 um (a sphere
    is lubricated by its partner and, at the same time, by the partner's periodic image: each
    image carries noise of its own). 1,500,000 adaptive steps (3.4e4 s, about 1,000 times the
    relative diffusion time across the box). The fraction of time with the gap in [0, 0.3] and
    [0.3, 1.0] um (r < L/2, where the free volume is the spherical shell) is the free-volume
    one within 5 %; statistical error from 10 blocks."""
    workdir = tmp_path
    write_sphere_data(workdir / "data.txt", ((0.0, PAIR_BOX),) * 3, [R1, R2], RHO_P,
                      [[1e-6, 1e-6, 1e-6], [5e-6, 5e-6, 5e-6]], v=np.zeros((2, 3)))
    mi = "{a}-lx*round(({a})/lx)"
    deck = (header("p p p", skin=3e-6) + pair_lines(vdw=False) + "timestep 1e-3\n" + field_fix()
            + f"fix int all epd/integrate adapt {fmt(xfrac)} 1e-9 1.0 temperature {fmt(T)} seed {seed}\n"
            + f"variable dx equal {mi.format(a='x[1]-x[2]')}\n"
            + f"variable dy equal {mi.format(a='y[1]-y[2]').replace('lx', 'ly')}\n"
            + f"variable dz equal {mi.format(a='z[1]-z[2]').replace('lx', 'lz')}\n"
            + f"variable gap equal sqrt(v_dx^2+v_dy^2+v_dz^2)-{fmt(R1 + R2)}\n"
            + 'fix out all print 10 "${gap}" file gap.txt screen no\n'
            + "thermo 500000\nrun 1500000\n")
    run(deck, workdir)
    gap = np.loadtxt(workdir / "gap.txt", comments="#")
    assert gap.min() >= HMIN * (1 - 1e-6)
    free_volume = PAIR_BOX**3 - 4.0 / 3.0 * math.pi * (R1 + R2) ** 3
    for lo, hi in [(0.0, 0.3e-6), (0.3e-6, 1.0e-6)]:
        shell = 4.0 / 3.0 * math.pi * ((R1 + R2 + hi) ** 3 - (R1 + R2 + lo) ** 3)
        inside = ((gap >= lo) & (gap < hi)).astype(float)
        frac, err = block_mean(inside)
        ratio, err = frac / (shell / free_volume), err / (shell / free_volume)
        print(f"gap in [{lo:.1e}, {hi:.1e}): {ratio:.4f} +- {err:.4f} of the free volume")
        assert err <= 0.025
        assert abs(ratio - 1.0) <= 0.05, (lo, hi, ratio, err)


def pair_lattice_run(workdir: Path, gap, nsteps, dt, nprocs=1, adhesion=False, every=None):
    """Doublets (R1, R2) on a cubic lattice 30 um apart (no two doublets within reach), each
    along a random direction at the given gap: lubrication only, or with van der Waals."""
    workdir.mkdir(parents=True, exist_ok=True)
    k = 12
    rng = np.random.default_rng(3)
    centres = (np.array([(i, j, l) for i in range(k) for j in range(k) for l in range(k)])
               + 0.5) * 30e-6
    u = rng.normal(size=centres.shape)
    u /= np.linalg.norm(u, axis=1)[:, None]
    x1 = centres + u * (R1 + gap / 2)
    x2 = centres - u * (R2 + gap / 2)
    n = len(centres)
    X = np.empty((2 * n, 3))
    X[0::2], X[1::2] = x1, x2
    R = np.tile([R1, R2], n)
    box = ((0.0, k * 30e-6),) * 3
    write_sphere_data(workdir / "data.txt", box, R, RHO_P, X, v=np.zeros_like(X))
    deck = (header("p p p", extra="processors * 1 1") + pair_lines(vdw=adhesion, A=A_H)
            + f"timestep {fmt(dt)}\n" + field_fix()
            + f"fix int all epd/integrate temperature {fmt(T)} seed 5\n"
            + dump(every or nsteps, "id xu yu zu") + f"thermo {nsteps}\nrun {nsteps}\n")
    run(deck, workdir, nprocs=nprocs)
    frames = read_dump(workdir / "dump.txt")
    return np.array([np.stack([f["xu"], f["yu"], f["zu"]], 1) for f in frames])


def test_pair_relative_and_centre_diffusivity(tmp_path):
    """1,728 lubricated doublets at h = 0.1 R1, 10 steps of 4e-5 s (r.m.s. relative normal
    displacement 0.03 h): along the line of centres the relative displacement has the variance
    2 kT t / (gamma_r + beta(h)) (gamma_r = g1 g2 / (g1 + g2), beta = 3 pi mu R_r^2 / (2h), the
    lubrication mobility) and the Stokes-weighted centre (g1 x1 + g2 x2) / (g1 + g2) the
    variance 2 kT t / (g1 + g2), both within 5 % (statistical error sqrt(2/n) = 3.4 %, and
    the centre's over three axes 2 %). The result is the same on 2 MPI ranks."""
    h = 0.1 * R1
    nsteps, dt = 10, 4e-5
    P = pair_lattice_run(tmp_path / "one", h, nsteps, dt)
    x1, x2 = P[:, 0::2], P[:, 1::2]
    g1, g2 = gamma(R1), gamma(R2)
    rel = x1 - x2
    n = rel[0] / np.linalg.norm(rel[0], axis=1)[:, None]
    d_rel = np.sum((rel[-1] - rel[0]) * n, axis=1)
    t = nsteps * dt
    beta = float(ref.lubrication_beta(h, R1, R2, MU))
    ratio_rel = np.var(d_rel) / (2.0 * KT * t / (g1 * g2 / (g1 + g2) + beta))
    assert abs(ratio_rel - 1.0) <= 0.05, ratio_rel
    centre = (g1 * x1 + g2 * x2) / (g1 + g2)
    ratio_c = np.var(centre[-1] - centre[0]) / (2.0 * KT * t / (g1 + g2))
    assert abs(ratio_c - 1.0) <= 0.05, ratio_c
    P2 = pair_lattice_run(tmp_path / "two", h, nsteps, dt, nprocs=2)
    np.testing.assert_allclose(P2[-1] - P[0], P[-1] - P[0], rtol=1e-9, atol=1e-12 * h)


def test_held_doublet_diffuses_as_one_body(tmp_path):
    """1,728 doublets held at hmin by van der Waals (A = 5e-20 J, about 1,000 kT at contact),
    200 steps at the Brownian bound of R1: the Stokes-weighted centre diffuses with
    kT/(g1 + g2) within 3 % (statistical error over 3 axes and 10 intervals 0.6 %), and every
    gap stays at hmin (noise on a held cluster moves it as one body)."""
    nsteps = 200
    P = pair_lattice_run(tmp_path, HMIN, nsteps, brownian_bound(R1), adhesion=True, every=20)
    x1, x2 = P[:, 0::2], P[:, 1::2]
    gaps = np.linalg.norm(x1 - x2, axis=2) - (R1 + R2)
    np.testing.assert_allclose(gaps, HMIN, rtol=1e-6)
    g1, g2 = gamma(R1), gamma(R2)
    centre = (g1 * x1 + g2 * x2) / (g1 + g2)
    d = np.diff(centre, axis=0)
    ratio = np.mean(d**2) / (2.0 * KT * 20 * brownian_bound(R1) / (g1 + g2))
    assert abs(ratio - 1.0) <= 0.03, ratio


# ============================================================================================
# 3. deposition under a weak field
# ============================================================================================
def weak_field_times(workdir: Path, xfrac, n=300, seed=99):
    """n spheres of 1 um, 2 um from the electrode xlo (fix wall/reflect at x = 8 um),
    Peclet v_inf R / D = 0.3, deposit freeze, no pair style; deposition times from the log."""
    workdir.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(2)
    X = np.column_stack([np.full(n, R1 + 2e-6), rng.uniform(0, 50e-6, n),
                         rng.uniform(0, 50e-6, n)])
    write_sphere_data(workdir / "data.txt", ((0.0, 10e-6), (0.0, 50e-6), (0.0, 50e-6)),
                      np.full(n, R1), RHO_P, X, v=np.zeros((n, 3)))
    zeta = -1.0e-3
    v_inf = 0.3 * diffusivity(R1) / R1
    efield = v_inf * MU / (ref.EPS0 * EPS_R * abs(zeta))
    deck = (header("f p p") + "timestep 1e-3\n"
            + field_fix("wall xlo 0.0", efield=(efield, 0.0, 0.0), zeta=zeta)
            + f"fix int all epd/integrate adapt {fmt(xfrac)} 1e-9 1.0 deposit freeze "
              f"temperature {fmt(T)} seed {seed} log dep.log\n"
            + "fix refl all wall/reflect xhi 8e-6\n"
            + "variable ndep equal f_int\n"
            + f"fix stop all halt 1000 v_ndep >= {n} error continue\n"
            + "thermo 10000\nrun 100000000\n")
    run(deck, workdir)
    _, rows = read_deposition_log(workdir / "dep.log")
    assert len(rows) == n and len({r[1] for r in rows}) == n
    return np.array([r[0] for r in rows])


def mean_first_passage(F, h0, hmax, R=R1):
    """Mean time for the normal coordinate of a sphere pressed by F onto the electrode, from gap
    h0 to hmin, reflected at hmax: the overdamped 1-D first passage with D_n = D h/(R+h) for
    h <= R (electrode lubrication) and D beyond,
    T = int_hmin^h0 dy (kT/F) (1 - exp(-F (hmax - y)/kT)) / D_n(y)
    (the lateral motion is free and independent)."""
    from scipy.integrate import quad
    D = diffusivity(R)

    def integrand(y):
        dn = D * y / (R + y) if y <= R else D
        return KT / F * -math.expm1(-F * (hmax - y) / KT) / dn

    near = quad(integrand, HMIN, R, limit=500, points=[1e-9, 1e-8, 1e-7])[0]
    return near + quad(integrand, R, h0, limit=200)[0]


def test_weak_field_deposition_times_converge(tmp_path):
    """Deposition of 1 um spheres under a weak field (Peclet 0.3), deposit freeze: the spheres
    take sub-steps of their own next to the electrode (its normal diffusivity D h/(R+h)
    vanishes), each with the Brownian-bridge test of an excursion to hmin. The mean deposition
    time at the default step control (xfrac 0.01, 600 spheres) is the closed-form mean first
    passage (129.7 s) within three standard errors, and the distribution agrees with that of a
    run with xfrac ten times smaller (300 spheres): means and medians within three standard
    errors (bootstrap), two-sample Kolmogorov-Smirnov p > 0.001.
    Measured means (s, +- one s.e.) over seeds: xfrac 0.01: 143.6 +- 9.3, 149.3 +- 9.2,
    138.4 +- 7.7, 126.5 +- 6.7, 140.0 +- 8.5 (300 spheres), 134.2 +- 5.0, 138.2 +- 5.6 (600),
    134.7 +- 3.7 (1,200): about 5 % above the exact value, which is 3 s.e. of their pooled
    mean (the jump of the electrode lubrication at h = R, crossed by global steps; see the
    docs); xfrac 0.001: 137.4 +- 7.5, 134.1 +- 7.9, 116.4 +- 6.7, 109.9 +- 6.0 (300),
    126.9 +- 5.0 (600). Without the sub-steps: 174 s (0.01) and 146 (0.001); without the
    bridge test either: 508 s."""
    from scipy.stats import ks_2samp
    a = np.sort(weak_field_times(tmp_path / "default", 0.01, n=600, seed=99))
    b = np.sort(weak_field_times(tmp_path / "fine", 0.001, n=300, seed=97))
    force = gamma(R1) * 0.3 * diffusivity(R1) / R1
    exact = mean_first_passage(force, 2e-6, 8e-6 - R1)
    se_a = a.std(ddof=1) / math.sqrt(a.size)
    print(f"mean deposition time {a.mean():.1f} +- {se_a:.1f} s (fine {b.mean():.1f}), "
          f"exact {exact:.1f} s")
    assert abs(a.mean() - exact) <= 3.0 * se_a
    rng = np.random.default_rng(0)
    for stat in (np.mean, np.median):
        boots = [stat(rng.choice(a, a.size)) - stat(rng.choice(b, b.size)) for _ in range(400)]
        assert abs(stat(a) - stat(b)) <= 3.0 * np.std(boots), (stat(a), stat(b))
    assert ks_2samp(a, b).pvalue > 1e-3
