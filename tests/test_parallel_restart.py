"""Consistency of the EPD styles across newton settings, MPI ranks and restarts; single()
against compute().

The dense configuration: ~200 polydisperse spheres (R = 2-25 um) in a box periodic in y and z
(ghost atoms and periodic images even on one rank) and bounded in x by the fix's xlo/xhi walls.
Every sphere is placed next to an existing one, so most spheres interact with several
neighbours; the gaps span the whole range: overlaps, below hmin, near hmin, up to the
cut-off. Coordinates are multiples of 2^-37 m, so x + L for periodic images is exact.

Norm for per-atom comparisons: |f_a - f_b| <= tol * S_i with S_i = sum over partners of
|F_ij| (from the numpy reference) + |fix parts|: the per-atom scale of the rounding error of
a sum of pair forces (|f_i| itself can be far smaller when contributions cancel).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import epd_reference as ref
from lammps_runner import read_dump, run_lammps, write_sphere_data
from test_forces import BOX as FBOX
from test_forces import (DUMP, THERMO, axis_pairs, fmt, forces, header, log_uniform, positions,
                         random_pairs, random_velocities, velocities)

MU = 1.0e-3
A_TYPES = {1: 5.0e-20, 2: 1.2e-19, 3: 3.0e-20}


def hamaker_matrix(explicit=None):
    """A_ij = sqrt(A_ii A_jj) unless given explicitly ((i, j) -> value)."""
    A = np.zeros((4, 4))
    for i in range(1, 4):
        for j in range(1, 4):
            A[i, j] = math.sqrt(A_TYPES[i] * A_TYPES[j])
    for (i, j), a in (explicit or {}).items():
        A[i, j] = A[j, i] = a
    return A


# --------------------------------------------------------------------------------------------
# the dense configuration
# --------------------------------------------------------------------------------------------

Q = ref.QUANTUM
L = ref.quantize(200e-6)  # box edge (all three); every period > 2 x (Ri + Rj + max R) = 150 um
BOX = ((0.0, L), (0.0, L), (0.0, L))
PERIODIC = (False, True, True)


def dense_configuration(seed=4001, n=200, rmin=2e-6, rmax=25e-6, hmin=ref.HMIN_DEFAULT,
                        vscale=1e-3):
    """Spheres grown from neighbours: gap to the chosen neighbour drawn from overlap (10 %),
    below hmin (10 %), near hmin (10 %), log-uniform to 0.6 max(R) (70 %); other pairs may
    overlap by at most 2 % of the smaller radius. Positions inside [R, L - R] in x."""
    rng = np.random.default_rng(seed)
    R = np.empty(0)
    x = np.empty((0, 3))
    while R.size < n:
        Rn = log_uniform(rng, rmin, rmax)
        if R.size == 0:
            xn = rng.uniform(0, L, 3)
        else:
            p = rng.integers(R.size)
            u = rng.normal(size=3)
            u /= np.linalg.norm(u)
            c = rng.uniform()
            if c < 0.1:
                g = -rng.uniform(0.001, 0.02) * min(Rn, R[p])
            elif c < 0.2:
                g = rng.uniform(0.05, 0.95) * hmin
            elif c < 0.3:
                g = hmin * rng.uniform(1.0, 3.0)
            else:
                g = log_uniform(rng, 1e-9, 0.6 * max(Rn, R[p]))
            xn = x[p] + u * (R[p] + Rn + g)
        xn[1:] %= L
        if not (Rn < xn[0] < L - Rn):
            continue
        if R.size:
            dx = x - xn
            dx[:, 1:] -= L * np.round(dx[:, 1:] / L)
            h = np.linalg.norm(dx, axis=1) - R - Rn
            if np.any(h < -0.02 * np.minimum(R, Rn)):
                continue
        R = np.append(R, Rn)
        x = np.vstack([x, xn])
    x = ref.quantize(x, Q)
    R = ref.quantize(R, Q)
    types = rng.integers(1, 4, n)
    v = rng.normal(0.0, vscale, (n, 3))
    dens = rng.uniform(2000.0, 3500.0, n)
    return x, R, types, v, dens


def dense_pair_reference(x, v, R, types, lub=None, vdw=None):
    return ref.pair_forces(x, v, R, types, box=BOX, periodic=PERIODIC, lubricate=lub, vdw=vdw)


def dense_header(newton="on"):
    return f"""units si
atom_style sphere
atom_modify map array
boundary f p p
newton {newton}
comm_modify vel yes
read_data data.txt
neighbor 1.0e-6 bin
neigh_modify every 1 delay 0 check yes
"""


# non-default settings everywhere, so that a lost setting changes the numbers
LUB = dict(mu=2.3e-3, cutoff=0.8, hmin=9e-10)
VDW = dict(cutoff=0.9, hmin=6e-10, shift=True)
A_EXPLICIT = {(1, 2): 8.1e-20, (2, 3): 4.4e-20}


def hybrid_pair_coeffs():
    """pair_style hybrid/overlay cannot mix across sub-styles: every I,J is set explicitly."""
    lines = ["pair_coeff * * epd/lubricate"]
    A = hamaker_matrix(A_EXPLICIT)
    for i in range(1, 4):
        for j in range(i, 4):
            lines.append(f"pair_coeff {i} {j} epd/vdw {fmt(A[i, j])}")
    return "\n".join(lines) + "\n"


def hybrid_pair_commands():
    return (f"pair_style hybrid/overlay epd/lubricate {fmt(LUB['mu'])} cutoff {fmt(LUB['cutoff'])}"
            f" hmin {fmt(LUB['hmin'])} epd/vdw cutoff {fmt(VDW['cutoff'])} hmin {fmt(VDW['hmin'])}\n"
            + hybrid_pair_coeffs() + "pair_modify shift yes\n")


def write_dense(workdir, cfg):
    x, R, types, v, dens = cfg
    write_sphere_data(workdir / "data.txt", BOX, R, dens, x, v, types, 3)


@pytest.fixture(scope="module")
def dense():
    cfg = dense_configuration()
    x, R, types, v, dens = cfg
    vdw = dict(A=hamaker_matrix(A_EXPLICIT), **VDW)
    pr = dense_pair_reference(x, v, R, types, lub=LUB, vdw=vdw)
    return cfg, pr


@pytest.fixture(scope="module")
def dense_runs(dense, tmp_path_factory, epd_plugin):
    """run 0 of the pair styles alone: newton on/off x 1/2 ranks."""
    cfg, _ = dense
    out = {}
    for newton in ("on", "off"):
        for nprocs in (1, 2):
            wd = tmp_path_factory.mktemp(f"dense_{newton}_{nprocs}")
            write_dense(wd, cfg)
            deck = (dense_header(newton) + hybrid_pair_commands()
                    + "compute pe all pe/atom pair\n" + DUMP.format(extra="c_pe")
                    + THERMO.format(cols="pe evdwl") + "run 0\n")
            res = run_lammps(deck, wd, nprocs=nprocs)
            out[newton, nprocs] = (read_dump(wd / "dump.txt")[0], res.thermo())
    return out


def test_dense_configuration_is_demanding(dense):
    """The configuration has what it claims: many interacting pairs, overlaps, gaps below
    and near hmin, and gaps near the cut-off."""
    (x, R, types, v, dens), pr = dense
    n = R.size
    i, j = np.triu_indices(n, 1)
    dx = x[i] - x[j]
    dx[:, 1:] -= L * np.round(dx[:, 1:] / L)
    h = np.linalg.norm(dx, axis=1) - R[i] - R[j]
    near = h <= LUB["cutoff"] * np.maximum(R[i], R[j])
    assert np.count_nonzero(near) >= 2 * n
    assert np.count_nonzero(h < 0) >= 10
    assert np.count_nonzero((h >= 0) & (h < VDW["hmin"])) >= 10
    assert np.count_nonzero((h > LUB["hmin"]) & (h < 3 * LUB["hmin"])) >= 5
    assert np.count_nonzero(near & (h > 0.3 * np.maximum(R[i], R[j]))) >= 20
    assert pr.npairs_lub >= 2 * n and pr.npairs_vdw >= 2 * n


def test_dense_forces_match_reference(dense, dense_runs):
    """Serial newton-on per-atom forces equal the brute-force numpy sum over all pairs
    (minimum image) to 1e-10 S_i; per-atom energies to 1e-10 of sum_j |U_ij|/2 + rounding."""
    (x, R, types, v, dens), pr = dense
    fr, th = dense_runs["on", 1]
    np.testing.assert_array_equal(positions(fr), x)
    err = np.linalg.norm(forces(fr) - pr.force, axis=1)
    assert np.all(err <= 1e-10 * pr.abs_sum), np.max(err / pr.abs_sum)
    # energies: the reference's total and per-atom energies (shift yes)
    assert abs(th["E_vdwl"][0] - pr.energy) <= 1e-10 * np.abs(pr.eatom).sum() * 2
    assert np.all(np.abs(fr["c_pe"] - pr.eatom) <= 1e-10 * np.abs(pr.eatom) + 1e-25)


def test_newton_third_law(dense_runs):
    """Sum of all pair forces vanishes: |sum_i f_i| <= 1e-12 sum_i |f_i| (per component), for
    every newton setting and rank count (walls absent: pair styles only)."""
    for key, (fr, _) in dense_runs.items():
        f = forces(fr)
        tot = np.abs(f.sum(axis=0))
        scale = np.abs(f).sum(axis=0)
        assert np.all(tot <= 1e-12 * scale), (key, tot, scale)


def test_newton_and_ranks_agree(dense, dense_runs):
    """newton on/off and 1/2 MPI ranks: per-atom forces agree to 1e-12 S_i, per-atom energies
    to 1e-12 of sum_j |U_ij|/2, total evdwl to 1e-12."""
    (_, _, _, _, _), pr = dense
    base, th0 = dense_runs["on", 1]
    f0 = forces(base)
    for key, (fr, th) in dense_runs.items():
        np.testing.assert_array_equal(fr["id"], base["id"])
        err = np.linalg.norm(forces(fr) - f0, axis=1)
        assert np.all(err <= 1e-12 * pr.abs_sum), (key, np.max(err / pr.abs_sum))
        assert np.all(np.abs(fr["c_pe"] - base["c_pe"]) <= 1e-12 * np.abs(pr.eatom) + 1e-30), key
        assert abs(th["E_vdwl"][0] - th0["E_vdwl"][0]) <= 1e-12 * np.abs(pr.eatom).sum() * 2


# --------------------------------------------------------------------------------------------
# dynamics with everything: granular contact + lubrication + vdW + field with walls
# --------------------------------------------------------------------------------------------

FIELD_FIX = ("fix field all epd/field efield -2.0e5 3.0e4 0.0 zeta -0.03 viscosity 1e-3 "
             "permittivity 78 kappa 1e8 gravity -9.81 0 0 fluid_density 1000 "
             f"wall xlo 0.0 wall xhi {fmt(L)}\n")
DYN_FIELD = dict(efield=(-2.0e5, 3.0e4, 0.0), zeta=-0.03, viscosity=1e-3, permittivity=78.0,
                 kappa=1e8, gravity=(-9.81, 0.0, 0.0), fluid_density=1000.0,
                 walls=[("xlo", 0.0), ("xhi", L)])


def dynamics_deck(newton, steps, dt):
    return (dense_header(newton)
            + "pair_style hybrid/overlay granular epd/lubricate 1e-3 epd/vdw\n"
            "pair_coeff * * granular hertz/material 1e7 0.5 0.3 tangential linear_nohistory 0.0 0.0\n"
            "pair_coeff * * epd/lubricate\n"
            "pair_coeff * * epd/vdw 5e-20\n"
            "fix nve all nve/sphere\n"
            + FIELD_FIX
            + f"timestep {fmt(dt)}\n"
            + DUMP.format(extra="").replace("dump d all custom 1", f"dump d all custom {steps}")
            + THERMO.format(cols=" ".join(f"f_field[{k}]" for k in range(1, 14)))
            + f"thermo {steps}\nrun {steps}\n")


@pytest.mark.parametrize("newton", ["on", "off"])
def test_dynamics_one_vs_two_ranks(tmp_path, newton):
    """300 steps of fix nve/sphere (dt = 1e-10 s: below m/beta = 4e-10 s of the stiffest
    lubricated pair, 2 um next to 25 um at hmin, and far below the contact time) with
    granular + epd/lubricate + epd/vdw + fix epd/field (walls xlo/xhi, gravity, buoyancy, added
    mass): 1 and 2 MPI ranks agree. Norms: positions |dx_i| <= 1e-10 max_k |x_k(t) - x_k(0)|
    + 4 ulp(x_i) (relative to the largest displacement: the coordinates themselves are 1e4
    times larger); velocities |dv_i| <= 1e-10 max_k |v_k|; f_field[1..12] to 1e-10 of the
    sum of the magnitudes of their parts, f_field[13] exactly."""
    cfg = dense_configuration(seed=4002, n=180, vscale=1e-2)
    steps, dt = 300, 1e-10
    out = {}
    for nprocs in (1, 2):
        wd = tmp_path / f"np{nprocs}"
        wd.mkdir()
        write_dense(wd, cfg)
        res = run_lammps(dynamics_deck(newton, steps, dt), wd, nprocs=nprocs)
        frames = read_dump(wd / "dump.txt")
        assert [f["timestep"] for f in frames] == [0, steps]
        out[nprocs] = (frames, res.thermo())
    x0 = positions(out[1][0][0])
    x1, x2 = positions(out[1][0][1]), positions(out[2][0][1])
    disp = np.max(np.linalg.norm(x1 - x0, axis=1))
    assert disp > 1e-10, "nothing moved"
    # unwrap periodic jumps (none expected in 300 steps, but be safe)
    d = x2 - x1
    d[:, 1:] -= L * np.round(d[:, 1:] / L)
    ulp = np.spacing(np.abs(x1)).max(axis=1)
    assert np.all(np.linalg.norm(d, axis=1) <= 1e-10 * disp + 4 * ulp), np.max(
        np.linalg.norm(d, axis=1)) / disp
    v1, v2 = velocities(out[1][0][1]), velocities(out[2][0][1])
    vmax = np.max(np.linalg.norm(v1, axis=1))
    assert np.all(np.linalg.norm(v2 - v1, axis=1) <= 1e-10 * vmax)
    t1, t2 = out[1][1], out[2][1]
    # scale of each vector component: sum of the magnitudes of its parts (final state)
    fr = out[1][0][1]
    rr = ref.field_fix_forces(positions(fr), v1, fr["radius"], fr["mass"], **DYN_FIELD)
    scale = np.concatenate([np.abs(p).sum(axis=0) for p in (rr.field, rr.drag, rr.gb, rr.wall)])
    for k in range(1, 13):
        a, b = t1[f"f_field[{k}]"][-1], t2[f"f_field[{k}]"][-1]
        assert abs(a - b) <= 1e-10 * scale[k - 1], (k, a, b, scale[k - 1])
    assert t1["f_field[13]"][-1] == t2["f_field[13]"][-1]
    assert t1["f_field[13]"][-1] > 0


# --------------------------------------------------------------------------------------------
# restart
# --------------------------------------------------------------------------------------------

RESTART_FIX = ("fix field all epd/field efield 1.0e5 -2.0e4 5.0e3 zeta -0.02 viscosity 2.3e-3 "
               "permittivity 80 kappa 3e7 gravity -9.81 0 0 fluid_density 1100 "
               f"wall xlo 0.0 wall xhi {fmt(L)} wall_cutoff 0.7 wall_hmin 1e-9\n")

RESTART_STYLES = {
    "hybrid": hybrid_pair_commands,
    "vdw": lambda: (f"pair_style epd/vdw cutoff {fmt(VDW['cutoff'])} hmin {fmt(VDW['hmin'])}\n"
                    + "".join(f"pair_coeff {i} {i} {fmt(A_TYPES[i])}\n" for i in (1, 2, 3))
                    + f"pair_coeff 1 2 {fmt(A_EXPLICIT[1, 2])}\npair_modify shift yes\n"),
    "lub": lambda: (f"pair_style epd/lubricate {fmt(LUB['mu'])} cutoff {fmt(LUB['cutoff'])} "
                    f"hmin {fmt(LUB['hmin'])}\npair_coeff 1 1\npair_coeff 2 2\npair_coeff 3 3\n"),
}


def restart_reference(style, cfg, fr):
    x, R, types, v, dens = cfg
    lub = LUB if style in ("hybrid", "lub") else None
    if style == "hybrid":
        vdw = dict(A=hamaker_matrix(A_EXPLICIT), **VDW)
    elif style == "vdw":
        vdw = dict(A=hamaker_matrix({(1, 2): A_EXPLICIT[1, 2]}), **VDW)
    else:
        vdw = None
    pr = dense_pair_reference(x, v, R, types, lub=lub, vdw=vdw)
    rr = ref.field_fix_forces(
        positions(fr), velocities(fr), fr["radius"], fr["mass"], efield=(1.0e5, -2.0e4, 5.0e3),
        zeta=-0.02, viscosity=2.3e-3, permittivity=80.0, kappa=3e7, gravity=(-9.81, 0, 0),
        fluid_density=1100.0, walls=[("xlo", 0.0), ("xhi", L)], wall_cutoff=0.7,
        wall_hmin=1e-9, other_forces=pr.force)
    scale = pr.abs_sum + sum(np.linalg.norm(p, axis=1) for p in (rr.field, rr.drag, rr.gb, rr.wall))
    return pr, rr, scale


@pytest.mark.parametrize("newton", ["on", "off"])
@pytest.mark.parametrize("style", list(RESTART_STYLES))
def test_restart_keeps_settings(tmp_path, style, newton):
    """write_restart / read_restart: the pair style and its coefficients come from the restart
    file (mu, cutoff, hmin, per-pair and mixed A_H, shift; all non-default; for hybrid/overlay
    only the sub-style settings, LAMMPS does not store hybrid coefficients), the fix is
    re-specified; `run 0` after read_restart gives per-atom forces within 1e-14 S_i of the
    original and per-atom energies within 1e-14 relative. The original run equals the
    reference with these settings (1e-10 S_i), and the reference with any one setting at its
    default differs by far more than that, so a setting lost in the restart would show."""
    cfg = dense_configuration(seed=4003, n=150)
    x, R, types, v, dens = cfg
    a = tmp_path / "original"
    b = tmp_path / "restarted"
    a.mkdir()
    b.mkdir()
    write_dense(a, cfg)
    extra = "compute pe all pe/atom pair\n"
    deck_a = (dense_header(newton) + RESTART_STYLES[style]() + RESTART_FIX + extra
              + DUMP.format(extra="c_pe") + THERMO.format(cols="pe") + "run 0\n"
              + "write_restart ../state.restart\n")
    run_lammps(deck_a, a)
    # LAMMPS's pair hybrid stores only its sub-styles' settings (mu, cutoff, hmin, shift) in a
    # restart file, not their coefficients (PairHybrid::write_restart): those are re-issued
    # for the hybrid case; the plain styles restore their coefficients from the file.
    deck_b = ((f"newton {newton}\n" if newton == "off" else "")
              + "read_restart ../state.restart\n"
              + (hybrid_pair_coeffs() if style == "hybrid" else "")
              + "comm_modify vel yes\nneighbor 1.0e-6 bin\nneigh_modify every 1 delay 0 check yes\n"
              + RESTART_FIX + extra + DUMP.format(extra="c_pe") + THERMO.format(cols="pe")
              + "run 0\n")
    res_b = run_lammps(deck_b, b)
    fa = read_dump(a / "dump.txt")[0]
    fb = read_dump(b / "dump.txt")[0]
    np.testing.assert_array_equal(positions(fa), positions(fb))
    np.testing.assert_array_equal(velocities(fa), velocities(fb))
    pr, rr, scale = restart_reference(style, cfg, fa)
    err = np.linalg.norm(forces(fb) - forces(fa), axis=1)
    assert np.all(err <= 1e-14 * scale), np.max(err / scale)
    assert np.all(np.abs(fb["c_pe"] - fa["c_pe"]) <= 1e-14 * np.abs(fa["c_pe"]))
    # the original obeys the non-default settings
    err_ref = np.linalg.norm(forces(fa) - rr.force, axis=1)
    assert np.all(err_ref <= 1e-10 * scale), np.max(err_ref / scale)
    if style != "lub":
        assert np.all(np.abs(fa["c_pe"] - pr.eatom) <= 1e-10 * np.abs(pr.eatom) + 1e-25)
        assert np.any(np.abs(pr.eatom) > 0)
    # sensitivity: each setting at its default would change some force by > 1e-8 S_i
    base_lub = LUB if style in ("hybrid", "lub") else None
    variants = []
    if base_lub:
        for k, default in (("mu", 1e-3), ("cutoff", 1.0), ("hmin", ref.HMIN_DEFAULT)):
            variants.append((dict(base_lub, **{k: default}), "keep"))
    if style != "lub":
        for k, default in (("cutoff", 1.0), ("hmin", ref.HMIN_DEFAULT)):
            variants.append(("keep", {k: default}))
        variants.append(("keep", {"A": "mixed"}))
    A0 = (hamaker_matrix(A_EXPLICIT) if style == "hybrid"
          else hamaker_matrix({(1, 2): A_EXPLICIT[1, 2]}))
    for lub_v, vdw_v in variants:
        lub = base_lub if lub_v == "keep" else lub_v
        vdw = None
        if style != "lub":
            vdw = dict(A=A0, **VDW)
            if vdw_v != "keep":
                if vdw_v.get("A") == "mixed":
                    vdw["A"] = hamaker_matrix()
                else:
                    vdw.update(vdw_v)
        alt = dense_pair_reference(x, v, R, types, lub=lub, vdw=vdw)
        diff = np.linalg.norm(alt.force - pr.force, axis=1)
        assert np.max(diff / scale) > 1e-8, (lub_v, vdw_v)  # >> the 1e-10 tolerance
    if style != "lub":
        # shift: energies with and without shift differ by >> their tolerance
        noshift = dense_pair_reference(x, v, R, types, vdw=dict(A=A0, **dict(VDW, shift=False)))
        etol = 1e-10 * np.abs(pr.eatom) + 1e-25
        assert np.max(np.abs(noshift.eatom - pr.eatom) / etol) > 100
    assert res_b.returncode == 0


# --------------------------------------------------------------------------------------------
# single() against compute()
# --------------------------------------------------------------------------------------------

SINGLE_STYLES = {
    "lub": (f"pair_style epd/lubricate {fmt(MU)}\npair_coeff * *\n", True, False),
    "vdw": ("pair_style epd/vdw\npair_coeff * * 5e-20\n", False, True),
    "hybrid": (f"pair_style hybrid/overlay epd/lubricate {fmt(MU)} epd/vdw\n"
               "pair_coeff * * epd/lubricate\npair_coeff * * epd/vdw 5e-20\n", True, True),
}


@pytest.mark.parametrize("style", list(SINGLE_STYLES))
def test_single_matches_compute(tmp_path, style):
    """compute pair/local (which calls single()) for isolated pairs: fx,fy,fz = del*fpair
    equals the dumped force on the first atom of the pair (1e-12 relative), force = r*fpair
    equals +-|F| (negative = attraction for vdW), dist is exact, eng equals the Hamaker energy
    for vdW (1e-10) and 0 for lubrication."""
    rng = np.random.default_rng(5001)
    ps = random_pairs(rng, 120, 1.0, ref.HMIN_DEFAULT, ntypes=1).extend(
        axis_pairs(rng, [3e-10, 0.0, -1e-9, 5e-10], ntypes=1))
    ps.types_i[:] = 1
    ps.types_j[:] = 1
    x, R, t = ps.layout()
    v = random_velocities(rng, x)
    write_sphere_data(tmp_path / "data.txt", FBOX, R, 2500.0, x, v, t, 1)
    pair_cmds, has_lub, has_vdw = SINGLE_STYLES[style]
    deck = (header() + pair_cmds
            + "compute pp all property/local patom1 patom2\n"
            + "compute pl all pair/local dist eng force fx fy fz\n"
            + "dump pl all local 1 pairs.txt c_pp[1] c_pp[2] c_pl[1] c_pl[2] c_pl[3] c_pl[4] "
              "c_pl[5] c_pl[6]\n"
            + "dump_modify pl format float %.17g\n"
            + DUMP.format(extra="") + "run 0\n")
    run_lammps(deck, tmp_path)
    fr = read_dump(tmp_path / "dump.txt")[0]
    f = forces(fr)
    loc = np.loadtxt(tmp_path / "pairs.txt", skiprows=9, ndmin=2)
    assert loc.shape[0] == ps.n
    a = loc[:, 0].astype(int) - 1
    b = loc[:, 1].astype(int) - 1
    assert sorted(np.minimum(a, b) // 2) == list(range(ps.n))
    assert np.all(a // 2 == b // 2)
    xa, xb = positions(fr)[a], positions(fr)[b]
    dist = np.sqrt(np.sum((xa - xb) ** 2, axis=1))
    np.testing.assert_array_equal(loc[:, 2], dist)
    fa = loc[:, 5:8]
    scale = np.linalg.norm(f[a], axis=1)
    assert np.all(scale > 0)
    assert np.all(np.linalg.norm(fa - f[a], axis=1) <= 1e-12 * scale)
    np.testing.assert_allclose(np.abs(loc[:, 4]), scale, rtol=1e-12)
    k = a // 2
    h = ps.gap[k]
    if has_vdw:
        U = ref.vdw_pair_energy(h, ps.Ri[k], ps.Rj[k], 5e-20)
        cond = ref.hamaker_energy_condition(np.maximum(h, ref.HMIN_DEFAULT), ps.Ri[k], ps.Rj[k])
        assert np.all(np.abs(loc[:, 3] - U) <= (1e-10 + 1e-15 * cond) * np.abs(U))
    else:
        assert np.all(loc[:, 3] == 0.0)
    if has_vdw and not has_lub:
        assert np.all(loc[:, 4] < 0)
