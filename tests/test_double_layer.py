"""pair_style epd/yukawa: the screened double-layer repulsion (Eqs 11-12) against the numpy
reference (tests/epd_reference.py), at kappa R = 1e3..1e5, at the cut-off edges, newton on/off,
1 vs 2 ranks, restart, bad input, and with fix epd/integrate.

The reference evaluates the energy of Eq 11 (generalised to two radii: each sphere its own
screening factor e^{kappa R}/(1 + kappa R)) in log space and the force as -dU/dr; the plugin
evaluates it with e^{-kappa h}. Isolated pairs use the bit-exact gaps of test_forces.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import epd_reference as ref
from lammps_runner import read_dump, run_lammps, write_sphere_data
from test_bad_input import assert_clean_error, make_deck, run_checked
from test_forces import (BOX, DUMP, RTOL, THERMO, PairSet, assert_forces_close, atom_labels,
                         axis_pairs, fmt, forces, header, log_uniform, near_hmin_gaps,
                         vdw_style, write_data)

ZETA = -0.02      # V
EPS_R = 78.0
MU = 1.0e-3


def field_fix(kappa, zeta=ZETA, fix_id="F", extra=""):
    """fix epd/field with no field: it only provides zeta, kappa and the permittivity (v = 0, so
    its drag is zero too)."""
    return (f"fix {fix_id} all epd/field efield 0 0 0 zeta {fmt(zeta)} viscosity {fmt(MU)} "
            f"permittivity {fmt(EPS_R)} kappa {fmt(kappa)} {extra}\n")


def yukawa_style(cutoff=None, hmin=None):
    return vdw_style(cutoff, hmin, name="epd/yukawa") + "\npair_coeff * *\n"


def random_gap_pairs(rng, n, hlo, hhi, rmin, rmax, ntypes=3) -> PairSet:
    """Radii log-uniform in [rmin, rmax], gaps log-uniform in [hlo, hhi] (capped at the
    default cut-off max(Ri, Rj)), random directions with exactly computable length."""
    Ri = ref.quantize(log_uniform(rng, rmin, rmax, n))
    Rj = ref.quantize(log_uniform(rng, rmin, rmax, n))
    ht = log_uniform(rng, hlo, np.minimum(hhi, np.maximum(Ri, Rj)))
    off = np.empty((n, 3))
    for k in range(n):
        d = ref.PYTHAGOREAN_DIRECTIONS[rng.integers(len(ref.PYTHAGOREAN_DIRECTIONS))]
        off[k], _ = ref.exact_pair_offset(Ri[k] + Rj[k] + ht[k], d, rng, ref.QUANTUM, "floor")
    return PairSet(Ri, Rj, off, rng.integers(1, ntypes + 1, n), rng.integers(1, ntypes + 1, n),
                   [f"random h={h:.3g}" for h in ht])


def pair_reference(ps: PairSet, x, kappa, cutoff=ref.CUTOFF_DEFAULT, hmin=ref.HMIN_DEFAULT):
    Fi = ref.yukawa_pair_force(x[1::2], x[0::2], ps.Ri, ps.Rj, ZETA, EPS_R, kappa, cutoff, hmin)
    f = np.empty_like(x)
    f[1::2] = Fi
    f[0::2] = -Fi
    return f


def run_pairs(workdir, ps: PairSet, kappa, style, extra_dump="", pre_run=""):
    x, R, t = ps.layout()
    write_data(workdir, x, R, np.zeros_like(x), t, 3)
    run_lammps(header() + style + field_fix(kappa) + pre_run + DUMP.format(extra=extra_dump)
               + "run 0\n", workdir)
    return x, read_dump(workdir / "dump.txt")[0]


# --------------------------------------------------------------------------------------------
# the reference against the paper (no LAMMPS)
# --------------------------------------------------------------------------------------------

def test_reference_reduces_to_paper():
    """Equal radii: U = q_eff V_el of Eq 11 and F = -dU/dr; F -> Eq 12 for kappa R >> 1 (ratio
    (kR/(1+kR))^2 exactly); F over the drag at v_inf -> xi2 of Table 1 at kappa R = 1e4, 1e5;
    unequal radii: U symmetric and between the two equal-radius values."""
    R, kappa = 1e-6, np.array([5e6, 5e7, 2e8, 3e8])            # kappa R = 5 .. 300
    h = np.array([1e-9, 1e-8, 5e-8, 2e-7])
    r = 2 * R + h
    q = ref.q_eff(R, ZETA, EPS_R, kappa)
    V = q / (4 * math.pi * ref.EPS0 * EPS_R) * (np.exp(kappa * R) / (1 + kappa * R)) ** 2 \
        * np.exp(-kappa * r) / r                                                      # Eq 11
    U = np.exp(ref.yukawa_log_energy(h, R, R, ZETA, EPS_R, kappa))
    np.testing.assert_allclose(U, q * V, rtol=1e-12)
    d = 1e-4 / kappa
    dU = (np.exp(ref.yukawa_log_energy(h + d, R, R, ZETA, EPS_R, kappa))
          - np.exp(ref.yukawa_log_energy(h - d, R, R, ZETA, EPS_R, kappa))) / (2 * d)
    F = ref.yukawa_force_magnitude(h, R, R, ZETA, EPS_R, kappa)
    np.testing.assert_allclose(-dU, F, rtol=1e-7)
    kR = kappa * R
    np.testing.assert_allclose(F / ref.yukawa_eq12_force(r, R, ZETA, EPS_R, kappa),
                               (kR / (1 + kR)) ** 2, rtol=1e-12)
    # Table 1: xi2 = 3 zeta e^{-kh} / (2 E kR (h + 2R)) is F_el / F_drag(v_inf) for kR >> 1
    E = 100.0
    for R_, k_ in ((1e-5, 1e9), (1e-4, 1e9)):
        hh = np.array([4e-10, 1e-9, 1e-8])
        drag = 6 * math.pi * MU * R_ * abs(ref.v_inf(E, ZETA, EPS_R, MU))
        xi2 = 3 * abs(ZETA) * np.exp(-k_ * hh) / (2 * E * k_ * R_ * (hh + 2 * R_))
        ratio = ref.yukawa_force_magnitude(hh, R_, R_, ZETA, EPS_R, k_) / drag / xi2
        assert np.all(np.abs(ratio - 1) < 10 / (k_ * R_)), ratio
    # unequal radii
    Ri, Rj, k = 1e-6, 4e-6, 1e8
    Uij = ref.yukawa_log_energy(1e-8, Ri, Rj, ZETA, EPS_R, k)
    assert Uij == pytest.approx(ref.yukawa_log_energy(1e-8, Rj, Ri, ZETA, EPS_R, k), rel=1e-14)
    lo, hi = sorted([ref.yukawa_force_magnitude(1e-8, R_, R_, ZETA, EPS_R, k) for R_ in (Ri, Rj)])
    assert lo < ref.yukawa_force_magnitude(1e-8, Ri, Rj, ZETA, EPS_R, k) < hi


# --------------------------------------------------------------------------------------------
# forces of isolated pairs
# --------------------------------------------------------------------------------------------

SETTINGS = [dict(cutoff=None, hmin=None, kappa=1e7), dict(cutoff=0.6, hmin=1e-9, kappa=3e7)]


@pytest.mark.parametrize("settings", SETTINGS, ids=["defaults", "custom"])
def test_yukawa_random_pairs(workdir, settings):
    """>= 200 random isolated pairs (radii 0.2..20 um, kappa R = 2..600, gaps up to 40/kappa)
    + gaps at the floor (contact, overlap): per-atom forces equal the reference (repulsive,
    floor hmin, cut-off Eq 20) to 1e-10 relative."""
    rng = np.random.default_rng(3001)
    kappa = settings["kappa"]
    c = 1.0 if settings["cutoff"] is None else settings["cutoff"]
    hmin = ref.HMIN_DEFAULT if settings["hmin"] is None else settings["hmin"]
    ps = random_gap_pairs(rng, 220, hmin, 40 / kappa, 2e-7, 2e-5).extend(
        axis_pairs(rng, near_hmin_gaps(hmin), rmin=2e-7, rmax=2e-5))
    x, fr = run_pairs(workdir, ps, kappa, yukawa_style(settings["cutoff"], settings["hmin"]))
    f = forces(fr)
    f_ref = pair_reference(ps, x, kappa, c, hmin)
    inside = ps.gap <= c * np.maximum(ps.Ri, ps.Rj)
    assert inside.sum() >= 150 and np.all(np.linalg.norm(f_ref[1::2][inside], axis=1) > 0)
    assert_forces_close(f, f_ref, labels=atom_labels(ps))
    # repulsion: the force on i points away from j
    assert np.all(np.sum(f[1::2][inside] * ps.offset[inside], axis=1) > 0)


def test_yukawa_kappa_R_1e4(workdir):
    """kappa = 1e9 (1 nm Debye length), R = 3..100 um: kappa R = 3e3..1e5, where e^{kappa R}
    overflows (Eq 12 as printed gives inf/nan). Forces and energies are finite, equal the
    log-space reference to 1e-10 relative up to kappa h = 600 (F ~ 1e-276 N), are exactly zero
    where the true value is below the smallest double (kappa h = 2000), and stay finite on
    contact and overlap (floored at hmin)."""
    kappa = 1e9
    gaps = np.array([-1e-8, 0.0, 2e-10, 4e-10, 4.000001e-10, 1e-9, 3e-9, 1e-8, 3e-8, 1e-7,
                     3e-7, 6e-7, 2e-6])
    radii = [(1e-5, 1e-5), (3e-6, 1e-5), (1e-4, 1e-4), (1e-4, 3e-6)]
    Ri = np.repeat([a for a, _ in radii], gaps.size)
    Rj = np.repeat([b for _, b in radii], gaps.size)
    ps = axis_pairs(np.random.default_rng(3002), np.tile(gaps, len(radii)), Ri, Rj)
    with np.errstate(over="ignore", invalid="ignore"):
        naive = ref.yukawa_eq12_force(2e-5 + 1e-9, 1e-5, ZETA, EPS_R, kappa)
    assert not np.isfinite(naive), "the naive form no longer overflows: the test is moot"
    x, fr = run_pairs(workdir, ps, kappa, yukawa_style(),
                      extra_dump="c_pe", pre_run="compute pe all pe/atom pair\n")
    f, pe = forces(fr), fr["c_pe"]
    assert np.all(np.isfinite(f)) and np.all(np.isfinite(pe))
    f_ref = pair_reference(ps, x, kappa)
    resolved = ps.gap < 1e-6
    # axis-aligned pairs: the largest component is the magnitude (a 2-norm would underflow)
    mag, mag_ref = np.abs(f[1::2]).max(axis=1), np.abs(f_ref[1::2]).max(axis=1)
    assert np.all(mag_ref[resolved] > 1e-300)
    np.testing.assert_allclose(np.log(mag[resolved]), np.log(mag_ref[resolved]), rtol=0,
                               atol=RTOL)
    assert_forces_close(f, f_ref, labels=atom_labels(ps))
    assert np.all(f[1::2][~resolved] == 0.0) and np.all(pe[1::2][~resolved] == 0.0)
    U = ref.yukawa_pair_energy(ps.gap, ps.Ri, ps.Rj, ZETA, EPS_R, kappa)
    np.testing.assert_allclose(2 * pe[1::2][resolved], U[resolved], rtol=RTOL)
    # below the floor the force is that of hmin, on contact as on overlap
    for k in range(len(radii)):
        m = mag[k * gaps.size:(k + 1) * gaps.size]
        # (F/r) del: one rounding of r apart
        assert m[0] == pytest.approx(m[1], rel=1e-14) and m[1] == pytest.approx(m[2], rel=1e-14)
        assert m[2] == pytest.approx(m[3], rel=1e-6)


@pytest.mark.parametrize("cutoff", [None, 0.45, 1.6])
def test_yukawa_cutoff_edge(workdir, cutoff):
    """Gap = c max(Ri,Rj)(1 + 1e-9): zero force and energy; (1 - 1e-9): the reference force
    and energy (kappa = 1e5, so that the force there is not negligible)."""
    rng = np.random.default_rng(3003)
    kappa, c, n = 1e5, 1.0 if cutoff is None else cutoff, 24
    Ri = ref.quantize(log_uniform(rng, 1e-6, 1e-4, n), ref.QUANTUM_FINE)
    Rj = ref.quantize(log_uniform(rng, 1e-6, 1e-4, n), ref.QUANTUM_FINE)
    hc = c * np.maximum(Ri, Rj)
    ps = axis_pairs(rng, np.concatenate([hc * (1 + 1e-9), hc * (1 - 1e-9)]), np.tile(Ri, 2),
                    np.tile(Rj, 2))
    x, fr = run_pairs(workdir, ps, kappa, yukawa_style(cutoff), extra_dump="c_pe",
                      pre_run="compute pe all pe/atom pair\n")
    f = forces(fr)
    assert np.all(f[: 2 * n] == 0.0), "force beyond the cut-off"
    assert np.all(fr["c_pe"][: 2 * n] == 0.0), "energy beyond the cut-off"
    f_ref = pair_reference(ps, x, kappa, c)
    assert np.all(np.linalg.norm(f_ref[2 * n:], axis=1) > 1e-30)
    assert_forces_close(f[2 * n:], f_ref[2 * n:])
    U = ref.yukawa_pair_energy(ps.gap, ps.Ri, ps.Rj, ZETA, EPS_R, kappa, c)[n:]
    assert np.all(U > 0)
    np.testing.assert_allclose(2 * fr["c_pe"][2 * n::2], U, rtol=RTOL)


@pytest.mark.parametrize("shift", [False, True], ids=["noshift", "shift"])
def test_yukawa_energy(workdir, shift):
    """Pair energies (compute pe/atom: U/2 on each atom; thermo evdwl in total) equal the
    reference, with pair_modify shift yes minus U at the cut-off; below hmin the linear
    continuation U(hmin) + F(hmin)(hmin - h)."""
    rng = np.random.default_rng(3004)
    kappa = 2e6
    n = 100
    Ri, Rj = log_uniform(rng, 1e-6, 1e-5, n), log_uniform(rng, 1e-6, 1e-5, n)
    gaps = np.concatenate([log_uniform(rng, ref.HMIN_DEFAULT, np.maximum(Ri, Rj)),
                           near_hmin_gaps(ref.HMIN_DEFAULT)])
    m = gaps.size - n
    ps = axis_pairs(rng, gaps, np.concatenate([Ri, log_uniform(rng, 1e-6, 1e-5, m)]),
                    np.concatenate([Rj, log_uniform(rng, 1e-6, 1e-5, m)]))
    pre = ("pair_modify shift yes\n" if shift else "") + "compute pe all pe/atom pair\n"
    x, R, t = ps.layout()
    write_data(workdir, x, R, np.zeros_like(x), t, 3)
    res = run_lammps(header() + yukawa_style() + pre + field_fix(kappa)
                     + DUMP.format(extra="c_pe") + THERMO.format(cols="pe evdwl") + "run 0\n",
                     workdir)
    fr = read_dump(workdir / "dump.txt")[0]
    U = ref.yukawa_pair_energy(ps.gap, ps.Ri, ps.Rj, ZETA, EPS_R, kappa, shift=shift)
    np.testing.assert_array_equal(fr["c_pe"][0::2], fr["c_pe"][1::2])
    np.testing.assert_allclose(2 * fr["c_pe"][0::2], U, rtol=RTOL, atol=1e-14 * np.abs(U).max())
    th = res.thermo()
    assert abs(th["E_vdwl"][0] - U.sum()) <= RTOL * np.abs(U).sum()
    if shift:
        hc = np.maximum(ps.Ri, ps.Rj)
        assert np.all(U < ref.yukawa_pair_energy(ps.gap, ps.Ri, ps.Rj, ZETA, EPS_R, kappa))
        assert np.all(ref.yukawa_pair_energy(hc, ps.Ri, ps.Rj, ZETA, EPS_R, kappa, shift=True)
                      == 0.0)


# --------------------------------------------------------------------------------------------
# many-body: newton on/off, 1 vs 2 ranks, restart, with van der Waals
# --------------------------------------------------------------------------------------------

DENSE_BOX = ((0.0, 4e-5),) * 3
DENSE_KAPPA = 5e6


def dense_config(seed=3010, n=160, rmin=1e-6, rmax=3e-6, min_gap=2e-8):
    """Non-overlapping spheres in a periodic 40 um box, many gaps within the cut-off."""
    rng = np.random.default_rng(seed)
    L = DENSE_BOX[0][1]
    x, R = [], []
    while len(x) < n:
        p, r = rng.uniform(0, L, 3), rng.uniform(rmin, rmax)
        ok = True
        for q, s in zip(x, R):
            d = p - q
            d -= L * np.round(d / L)
            if np.linalg.norm(d) < r + s + min_gap:
                ok = False
                break
        if ok:
            x.append(p)
            R.append(r)
    return np.array(x), np.array(R)


def dense_deck(newton, style, extra="", fix_extra=""):
    return (f"""units si
atom_style sphere
atom_modify map array
boundary p p p
newton {newton}
comm_modify vel yes
read_data data.txt
neighbor 1.0e-6 bin
neigh_modify every 1 delay 0 check yes
""" + style + field_fix(DENSE_KAPPA, extra=fix_extra) + extra + DUMP.format(extra="")
            + THERMO.format(cols="pe evdwl") + "run 0\n")


def dense_forces(workdir, newton="on", nprocs=1, style=None, extra=""):
    x, R = dense_config()
    workdir.mkdir(parents=True, exist_ok=True)
    write_sphere_data(workdir / "data.txt", DENSE_BOX, R, 2500.0, x)
    res = run_lammps(dense_deck(newton, style or yukawa_style(cutoff=0.8, hmin=1e-9), extra),
                     workdir, nprocs=nprocs)
    return x, R, forces(read_dump(workdir / "dump.txt")[0]), res.thermo()


@pytest.mark.parametrize("newton,nprocs", [("on", 1), ("off", 1), ("on", 2), ("off", 2)])
def test_yukawa_newton_and_ranks(workdir, newton, nprocs):
    """160 spheres in a periodic box (minimum image): per-atom forces and the total energy equal
    the all-pairs reference (1e-10 of the per-atom sum of |F_ij|), whatever newton and the
    number of ranks."""
    x, R, f, th = dense_forces(workdir, newton, nprocs)
    res = ref.pair_forces(x, None, R, box=DENSE_BOX, periodic=(True,) * 3,
                          yukawa=dict(zeta=ZETA, eps_r=EPS_R, kappa=DENSE_KAPPA, cutoff=0.8,
                                      hmin=1e-9))
    assert np.count_nonzero(res.abs_sum) >= 100
    assert_forces_close(f, res.force, rtol=0.0, atol_scale=RTOL * res.abs_sum)
    assert abs(th["E_vdwl"][0] - res.energy) <= RTOL * abs(res.energy)


@pytest.mark.parametrize("nprocs", [1, 2])
def test_yukawa_with_vdw_overlay(workdir, nprocs):
    """The deck's overlay granular + epd/lubricate + epd/vdw + epd/yukawa (four sub-styles: LAMMPS
    22Jul2025 needs the tie-break of epd/yukawa's list cut-off to order their lists), at rest
    and without contacts: the sum of the van der Waals and double-layer references."""
    style = ("pair_style hybrid/overlay granular epd/lubricate 1e-3 epd/vdw epd/yukawa\n"
             "pair_coeff * * granular hertz/material 1e8 0.5 0.3 tangential linear_history 10 1 "
             "0.3 damping tsuji\npair_coeff * * epd/lubricate\npair_coeff * * epd/vdw 5e-20\n"
             "pair_coeff * * epd/yukawa\n")
    x, R, f, _ = dense_forces(workdir, nprocs=nprocs, style=style)
    res = ref.pair_forces(x, None, R, box=DENSE_BOX, periodic=(True,) * 3, vdw=dict(A=5e-20),
                          yukawa=dict(zeta=ZETA, eps_r=EPS_R, kappa=DENSE_KAPPA))
    assert_forces_close(f, res.force, rtol=0.0, atol_scale=RTOL * res.abs_sum)


def test_yukawa_restart(workdir):
    """write_restart / read_restart keeps the style, its cut-off, hmin, shift and pair_coeff;
    fix epd/field (not in restart files) is given again: the forces and energy are identical."""
    extra = "pair_modify shift yes\nwrite_restart r.bin\n"
    x, R, f1, th1 = dense_forces(workdir / "a", style=yukawa_style(cutoff=0.8, hmin=1e-9),
                                 extra=extra)
    deck = ("units si\natom_style sphere\natom_modify map array\nread_restart ../a/r.bin\n"
            "neighbor 1.0e-6 bin\nneigh_modify every 1 delay 0 check yes\ncomm_modify vel yes\n"
            + field_fix(DENSE_KAPPA) + DUMP.format(extra="") + THERMO.format(cols="pe evdwl")
            + "run 0\n")
    res = run_lammps(deck, workdir / "b")
    f2 = forces(read_dump(workdir / "b" / "dump.txt")[0])
    np.testing.assert_array_equal(f2, f1)
    assert res.thermo()["E_vdwl"][0] == th1["E_vdwl"][0]
    ref_res = ref.pair_forces(x, None, R, box=DENSE_BOX, periodic=(True,) * 3,
                              yukawa=dict(zeta=ZETA, eps_r=EPS_R, kappa=DENSE_KAPPA, cutoff=0.8,
                                          hmin=1e-9, shift=True))
    assert abs(th1["E_vdwl"][0] - ref_res.energy) <= RTOL * np.abs(ref_res.eatom).sum() * 2


# --------------------------------------------------------------------------------------------
# bad input: a clean error that names epd/yukawa and the argument
# --------------------------------------------------------------------------------------------

FIELD_KAPPA = ("fix epd all epd/field efield 100 0 0 zeta -1e-3 viscosity 1e-3 permittivity 78 "
               "kappa 1e9")
YUK = "pair_style epd/yukawa {}\npair_coeff * * {}"

BAD = {
    "unknown-keyword": (dict(pair=YUK.format("foo 2", ""), fix=FIELD_KAPPA), (r"\bfoo\b",)),
    "zero-cutoff": (dict(pair=YUK.format("cutoff 0", ""), fix=FIELD_KAPPA), (r"\bcutoff\b",)),
    "negative-hmin": (dict(pair=YUK.format("hmin -1e-9", ""), fix=FIELD_KAPPA), (r"\bhmin\b",)),
    "nonnumeric-hmin": (dict(pair=YUK.format("hmin tiny", ""), fix=FIELD_KAPPA),
                        (r"\bhmin\b", r"\btiny\b")),
    "cutoff-missing-value": (dict(pair=YUK.format("cutoff", ""), fix=FIELD_KAPPA),
                             (r"\bcutoff\b",)),
    "coeff-extra-arg": (dict(pair=YUK.format("", "1.0"), fix=FIELD_KAPPA), (r"pair.?coeff",)),
    "no-field-fix": (dict(pair=YUK.format("", "")), (r"epd/field",)),
    "field-without-kappa": (dict(pair=YUK.format("", ""), fix=FIELD_KAPPA.replace(" kappa 1e9",
                                                                                    "")),
                            (r"\bkappa\b", r"epd/field")),
    "two-field-fixes": (dict(pair=YUK.format("", ""),
                             fix=FIELD_KAPPA + "\n" + FIELD_KAPPA.replace("fix epd", "fix epd2")),
                        (r"epd/field", r"\b2\b")),
    "atom-style-atomic": (dict(atom_style="atomic", pair=YUK.format("", ""), fix=""),
                          ("radius",)),
    "units-lj": (dict(units="lj", pair=YUK.format("", ""), fix=""), (r"\bunits\b", r"\bsi\b")),
}


@pytest.mark.parametrize("case", list(BAD))
def test_yukawa_bad_input(case, tmp_path):
    kwargs, patterns = BAD[case]
    res = run_checked(make_deck(**kwargs), tmp_path)
    assert_clean_error(res, "epd/yukawa", patterns)


def test_yukawa_bad_input_mpi(tmp_path):
    kwargs, patterns = BAD["field-without-kappa"]
    res = run_checked(make_deck(**kwargs), tmp_path, nprocs=2)
    assert_clean_error(res, "epd/yukawa", patterns)


def test_yukawa_valid_base_deck(tmp_path):
    """The decks above without their one change run (so each error is due to that change)."""
    res = run_checked(make_deck(pair=YUK.format("cutoff 1.0 hmin 1e-9", ""), fix=FIELD_KAPPA,
                                run="run 10"), tmp_path)
    assert res.returncode == 0 and not res.error_lines, res.output[-3000:]


# --------------------------------------------------------------------------------------------
# fix epd/integrate: the double layer is re-evaluated at the midpoint like van der Waals
# --------------------------------------------------------------------------------------------

SEP_R, SEP_KAPPA, SEP_ZETA = 1e-6, 1e8, -0.05


def separation_rate(h):
    """Two free equal spheres pushed apart by the double layer against Stokes drag and pair
    lubrication, overdamped, by symmetry v2 = -v1 = u: (6 pi mu R + 2 beta) dh/dt = 2 F(h)."""
    F = ref.yukawa_force_magnitude(h, SEP_R, SEP_R, SEP_ZETA, EPS_R, SEP_KAPPA)
    return 2 * F / (6 * math.pi * MU * SEP_R + 2 * ref.lubrication_beta(h, SEP_R, SEP_R, MU))


def separation_reference(h0, T, n=20000):
    """Gap at time T (classical RK4 with n steps: converged to ~1e-15)."""
    h, dt = h0, T / n
    for _ in range(n):
        k1 = separation_rate(h)
        k2 = separation_rate(h + 0.5 * dt * k1)
        k3 = separation_rate(h + 0.5 * dt * k2)
        k4 = separation_rate(h + dt * k3)
        h += dt * (k1 + 2 * k2 + 2 * k3 + k4) / 6
    return h


def separation_run(workdir, nsteps, T, h0):
    workdir.mkdir(parents=True, exist_ok=True)
    R = SEP_R
    write_sphere_data(workdir / "data.txt", ((-2e-5, 2e-5),) * 3, [R, R], 2500.0,
                      [[-(R + h0 / 2), 0, 0], [R + h0 / 2, 0, 0]])
    deck = (f"""units si
atom_style sphere
atom_modify map array
boundary f f f
read_data data.txt
neighbor 1e-6 bin
neigh_modify every 1 delay 0 check yes
comm_modify vel yes
pair_style hybrid/overlay epd/lubricate {fmt(MU)} epd/yukawa
pair_coeff * * epd/lubricate
pair_coeff * * epd/yukawa
timestep {fmt(T / nsteps)}
""" + field_fix(SEP_KAPPA, zeta=SEP_ZETA, fix_id="epd")
            + "fix int all epd/integrate inertia no\n"
            + "variable gap equal x[2]-x[1]-" + fmt(2 * R) + "\n"
            + f"run {nsteps}\n" + 'print "GAP $(v_gap:%.17g)"\n')
    res = run_lammps(deck, workdir)
    return float([ln.split()[1] for ln in res.output.splitlines() if ln.startswith("GAP ")][-1])


def test_integrate_double_layer_second_order(workdir):
    """Two free spheres at h0 = 2/kappa separate under the double layer (overdamped, lubricated):
    the gap after T converges to the quadrature at second order in dt (the repulsion is taken at
    the midpoint of each step, as van der Waals is); with only the start-of-step force the
    order would be 1."""
    h0 = 2.0 / SEP_KAPPA
    T = 2.0 * h0 / separation_rate(h0)
    h_ref = separation_reference(h0, T)
    assert h_ref > 1.5 * h0
    errs = [abs(separation_run(workdir / f"n{n}", n, T, h0) - h_ref) for n in (10, 20, 40)]
    orders = [math.log2(errs[k] / errs[k + 1]) for k in range(2)]
    assert errs[-1] < 1e-3 * (h_ref - h0), errs
    assert all(1.7 <= p <= 2.6 for p in orders), (errs, orders)
