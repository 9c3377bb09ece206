"""Accurate lubrication resistances (`pair_style epd/lubricate ... resistance accurate`,
`fix epd/field ... wall_resistance accurate`) against independent references:

* electrode: Brenner's (1961) exact series, evaluated here in its original form (Table 1 of the
  paper reproduced), and the issue's figures (1 + R/h is 6.3 % low at h/R = 0.4, 0.9 % at 0.01);
  the force of fix epd/field; a lone overdamped approach with fix epd/integrate against
  scipy's solve_ivp of (6 pi mu R) lambda(h) dh/dt = -6 pi mu R v_inf;
* pair: Jeffrey & Onishi's (1984) near-contact X11A, X12A for size ratios 1, 0.5, 0.25 with the
  O(1) constants from their series (the recurrence reimplemented here, partial sums averaged
  over m = 30..60) in the relative resistance of docs/pair_epd_lubricate.rst;
  F_j = -F_i exactly for unequal radii, the same bits with newton on/off and on 1 or 2 ranks;
  an approach onto a deposited sphere under fix epd/integrate against a quadrature;
* a restart keeps the choice; bad values are errors naming the style and the keyword.
The paper's law stays the default: the rest of the suite runs unchanged.
"""

from __future__ import annotations

import math
from functools import lru_cache
from math import comb, log

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from lammps_runner import read_dump, run_lammps, write_sphere_data
from test_forces import header

MU = 1.0e-3
EPS_R, ZETA, E_FIELD = 78.0, -1.0e-3, 100.0
EPS0 = 8.8541878128e-12
V_INF = EPS0 * EPS_R * abs(ZETA) * E_FIELD / MU
HMIN = 4e-10


def fmt(x) -> str:
    return f"{float(x):.17g}"


# --- electrode: Brenner (1961) -------------------------------------------------------------
def brenner_lambda(eps: float) -> float:
    """Brenner's Eq 2.19 as printed, at a = acosh(1 + h/R), summed until the terms vanish."""
    a = math.acosh(1.0 + eps)
    s, total = math.sinh(a), 0.0
    for n in range(1, 200000):
        k = 2 * n + 1
        num = 2.0 * math.sinh(k * a) + k * math.sinh(2.0 * a)
        den = 4.0 * math.sinh((n + 0.5) * a) ** 2 - k * k * s * s
        term = n * (n + 1) / ((2 * n - 1) * (2 * n + 3)) * (num / den - 1.0)
        total += term
        if n > 3 and abs(term) < 1e-16 * abs(total):
            break
    return 4.0 / 3.0 * s * total


def test_brenner_table_and_issue_figures():
    """Brenner 1961 Table 1 (a = acosh(d/R): lambda) and the issue's 6.3 % / 0.9 %."""
    for a, lam in [(0.5, 9.2518), (1.0, 3.0361), (1.5, 1.8375), (2.0, 1.4129), (2.5, 1.2220),
                   (3.0, 1.1252)]:
        assert brenner_lambda(math.cosh(a) - 1.0) == pytest.approx(lam, abs=6e-5)
    assert 1.0 - 3.5 / brenner_lambda(0.4) == pytest.approx(0.063, abs=5e-4)
    assert 1.0 - 101.0 / brenner_lambda(0.01) == pytest.approx(0.009, abs=5e-4)


# --- pair: Jeffrey & Onishi (1984) ----------------------------------------------------------
def _base(n, p, q):
    """The cases without recursion: out of range (0) and P_n00 = V_n00 = delta_n1; else None."""
    if p < 0 or q < 0:
        return 0.0
    if p == 0 and q == 0:
        return 1.0 if n == 1 else 0.0
    return None


@lru_cache(maxsize=None)
def _p(n, p, q):
    if (b := _base(n, p, q)) is not None:
        return b
    return sum(comb(n + s, n) * (
        n * (2 * n + 1) * (2 * n * s - n - s + 2) / (2 * (n + 1) * (2 * s - 1) * (n + s))
        * _p(s, q - s, p - n + 1)
        - n * (2 * n - 1) / (2 * (n + 1)) * _p(s, q - s, p - n - 1)
        - n * (4 * n * n - 1) / (2 * (n + 1) * (2 * s + 1)) * _v(s, q - s - 2, p - n + 1))
        for s in range(1, q + 1))


@lru_cache(maxsize=None)
def _v(n, p, q):
    if (b := _base(n, p, q)) is not None:
        return b
    return _p(n, p, q) - 2 * n / ((n + 1) * (2 * n + 3)) * sum(
        comb(n + s, n) * _p(s, q - s, p - n - 1) for s in range(1, q + 1))


def g123(lam):
    c = (1 + lam) ** 3
    return (2 * lam ** 2 / c, lam * (1 + 7 * lam + lam ** 2) / (5 * c),
            (1 + 18 * lam - 29 * lam ** 2 + 18 * lam ** 3 + lam ** 4) / (42 * c))


@lru_cache(maxsize=None)
def jo_constants(lam, m_lo=30, m_hi=60):
    """A11X(lam), A12X(lam) of J&O Eqs 3.22-3.23 (any lam > 0). Their partial sums oscillate
    about the limit by ~3e-4 at m ~ 50: the mean of those truncated at m_lo..m_hi (~1e-4)."""
    g1, g2, g3 = g123(lam)

    def term(m):
        fm = sum(_p(1, m - q, q) * lam ** q for q in range(m + 1)) / (1 + lam) ** m
        return fm - g1 - 2 * g2 / m + 4 * g3 / (m * (m + 2))
    s11, s12, even, odd = [], [], 1 - g1 / 4 - g3, 0.0
    for m in range(1, m_hi + 1):
        if m % 2 == 0:
            even += term(m)
            if m >= m_lo:
                s11.append(even)
        else:
            odd += term(m)
            if m >= m_lo:
                s12.append(-2 / (1 + lam) * (g1 / 4 + 2 * g2 * log(2) - 2 * g3 + odd))
    return float(np.mean(s11)), float(np.mean(s12))


def test_jeffrey_onishi_equal_sphere_constants():
    """J&O 1984 for equal spheres: A11X = 0.9954, A12X = -0.3502; X12A is symmetric in 1 <-> 2
    (A12X(lam) = A12X(1/lam))."""
    a11, a12 = jo_constants(1.0)
    assert a11 == pytest.approx(0.9954, abs=2e-4) and a12 == pytest.approx(-0.3502, abs=2e-4)
    assert jo_constants(0.5)[1] == pytest.approx(jo_constants(2.0)[1], rel=1e-9)


def accurate_pair_resistance(ri, rj, gap, mu=MU, cutoff=1.0, hmin=HMIN):
    """docs/pair_epd_lubricate.rst: 6 pi mu a1 [g1/xi + g2 ln(1/xi) + g3 xi ln(1/xi) + C(lam)],
    a1 the larger sphere, C from the near-contact matrix, tapered over the outer half of the
    cut-off."""
    a1, a2 = max(ri, rj), min(ri, rj)
    lam = a2 / a1
    h = max(gap, hmin)
    xi = 2 * h / (ri + rj)
    b11, b12 = jo_constants(lam)
    b22 = lam * jo_constants(1 / lam)[0]
    b12 *= (1 + lam) / 2
    c = (b11 * b22 - b12 ** 2) / (b11 + b22 + 2 * b12) - lam / (1 + lam)
    g1, g2, g3 = g123(lam)
    f = max(0.0, g1 / xi + g2 * log(1 / xi) + g3 * xi * log(1 / xi) + c)
    half = 0.5 * cutoff * a1
    t = min(1.0, max(0.0, (h - half) / half))
    return (1 - t * t * (3 - 2 * t)) * 6 * math.pi * mu * a1 * f


# --- decks ----------------------------------------------------------------------------------
BOX = ((-1e-4, 1e-4), (-1e-4, 1e-4), (-1e-4, 1e-4))


def pair_layout(rng, n_per_ratio=24):
    """Isolated pairs (2k, 2k+1) of size ratios 1, 0.5, 0.25, gaps log-spread over
    [hmin/2, 1.05 max R], random orientation and velocities."""
    x, R, v = [], [], []
    k = 0
    for lam in (1.0, 0.5, 0.25):
        for _ in range(n_per_ratio):
            a1 = rng.uniform(1e-6, 4e-6)
            a2 = lam * a1
            ri, rj = (a1, a2) if k % 2 == 0 else (a2, a1)
            gap = math.exp(rng.uniform(math.log(0.5 * HMIN), math.log(1.05 * a1)))
            n = rng.normal(size=3)
            n /= np.linalg.norm(n)
            c = np.array([-9e-5 + 2.5e-5 * (k % 7), -9e-5 + 2.5e-5 * ((k // 7) % 7),
                          -9e-5 + 2.5e-5 * (k // 49)])
            x += [c, c + (ri + rj + gap) * n]
            R += [ri, rj]
            v += [rng.normal(0, 1e-6, 3), rng.normal(0, 1e-6, 3)]
            k += 1
    return np.array(x), np.array(R), np.array(v)


def lub_deck(law, newton="on", extra=""):
    return header(newton) + f"""pair_style epd/lubricate {fmt(MU)} resistance {law}
pair_coeff * *
dump d all custom 1 dump.txt id x y z vx vy vz fx fy fz
dump_modify d format float %.17g sort id
{extra}run 0
"""


def forces(frame):
    return np.column_stack([frame["fx"], frame["fy"], frame["fz"]])


@pytest.fixture(scope="module")
def pairs(tmp_path_factory):
    rng = np.random.default_rng(2024)
    x, R, v = pair_layout(rng)
    root = tmp_path_factory.mktemp("accurate_pairs")
    runs = {}
    for name, law, newton, nprocs in [("paper", "paper", "on", 1), ("on1", "accurate", "on", 1),
                                      ("off1", "accurate", "off", 1),
                                      ("on2", "accurate", "on", 2),
                                      ("off2", "accurate", "off", 2)]:
        wd = root / name
        wd.mkdir()
        write_sphere_data(wd / "data.txt", BOX, R, 2500.0, x, v)
        run_lammps(lub_deck(law, newton), wd, nprocs=nprocs)
        runs[name] = forces(read_dump(wd / "dump.txt")[0])
    return x, R, v, runs


def test_accurate_pair_forces_match_jeffrey_onishi(pairs):
    """Per atom F_i = -beta(h) ((v_i - v_j).n) n with beta of J&O (reference above), to 1e-9
    relative plus 6 pi mu a1 |v_n| 5e-4 (the series' truncations here and in the core, ~1e-4 in
    each constant); zero beyond the cut-off; F_j = -F_i exactly; the paper's Eq 17 differs by
    more than 5 % (so the comparison can fail)."""
    x, R, v, runs = pairs
    f = runs["on1"]
    ref, slack = np.zeros_like(f), np.zeros(len(R))
    for k in range(0, len(R), 2):
        d = x[k] - x[k + 1]
        r = np.linalg.norm(d)
        gap = r - (R[k] + R[k + 1])
        if gap > max(R[k], R[k + 1]):
            continue
        n = d / r
        vn = (v[k] - v[k + 1]) @ n
        ref[k] = -accurate_pair_resistance(R[k], R[k + 1], gap) * vn * n
        ref[k + 1] = -ref[k]
        slack[k] = slack[k + 1] = 6 * math.pi * MU * max(R[k], R[k + 1]) * abs(vn) * 5e-4
    err = np.linalg.norm(f - ref, axis=1)
    scale = np.linalg.norm(ref, axis=1)
    assert np.all(err <= 1e-9 * scale + slack), np.max((err - 1e-9 * scale) / (slack + 1e-300))
    assert np.count_nonzero(scale) >= 0.8 * len(R)
    np.testing.assert_array_equal(f[0::2], -f[1::2])
    near = scale > 0
    rel = np.linalg.norm(runs["paper"] - f, axis=1)[near] / scale[near]
    assert np.max(rel) > 0.05


def test_accurate_pair_symmetric_newton_and_ranks(pairs):
    """Unequal radii: the same bits with newton on/off and on 1 or 2 ranks."""
    runs = pairs[3]
    for name in ("off1", "on2", "off2"):
        np.testing.assert_array_equal(runs[name], runs["on1"], err_msg=name)


def test_accurate_pair_restart_keeps_choice(tmp_path):
    """write_restart / read_restart keeps `resistance accurate`: the same forces after it."""
    rng = np.random.default_rng(7)
    x, R, v = pair_layout(rng, 4)
    write_sphere_data(tmp_path / "data.txt", BOX, R, 2500.0, x, v)
    run_lammps(lub_deck("accurate", extra="write_restart state.rst\n"), tmp_path)
    before = forces(read_dump(tmp_path / "dump.txt")[0])
    deck = """units si
read_restart state.rst
comm_modify vel yes
neighbor 1e-6 bin
pair_coeff * *
dump d all custom 1 dump2.txt id x y z vx vy vz fx fy fz
dump_modify d format float %.17g sort id
run 0
"""
    run_lammps(deck, tmp_path)
    np.testing.assert_array_equal(forces(read_dump(tmp_path / "dump2.txt")[0]), before)


# --- electrode --------------------------------------------------------------------------------
def field_deck(law, steps="run 0\n", integrate=""):
    return f"""units si
atom_style sphere
atom_modify map array
boundary f p p
comm_modify vel yes
read_data data.txt
neighbor 1e-6 bin
fix epd all epd/field efield {fmt(E_FIELD)} 0 0 zeta {fmt(ZETA)} viscosity {fmt(MU)} \
permittivity {fmt(EPS_R)} wall xlo 0.0 wall_resistance {law}
{integrate}dump d all custom 1 dump.txt id x vx fx
dump_modify d format float %.17g sort id
{steps}"""


def test_accurate_wall_force(tmp_path):
    """fix epd/field: the accurate wall force minus the paper's is
    -6 pi mu R [(lambda(h/R) - 1) - R/h] v_x within the cut-off h <= R, zero beyond; lambda to
    1e-4 (the core's matched near-contact form below h/R = 0.005 is within 5e-5 of the series)."""
    rng = np.random.default_rng(11)
    n = 40
    R = rng.uniform(1e-6, 5e-6, n)
    eps = np.exp(rng.uniform(math.log(2e-4), math.log(1.3), n))
    x = np.column_stack([R * (1 + eps), rng.uniform(-9e-5, 9e-5, n), rng.uniform(-9e-5, 9e-5, n)])
    v = np.column_stack([rng.normal(0, 1e-7, n), np.zeros(n), np.zeros(n)])
    box = ((0.0, 1e-4), (-1e-4, 1e-4), (-1e-4, 1e-4))
    out = {}
    for law in ("paper", "accurate"):
        wd = tmp_path / law
        wd.mkdir()
        write_sphere_data(wd / "data.txt", box, R, 2500.0, x, v)
        run_lammps(field_deck(law), wd)
        out[law] = read_dump(wd / "dump.txt")[0]["fx"]
    gamma = 6 * math.pi * MU * R
    floored = np.maximum(eps, HMIN / R)  # both laws hold the gap at wall_hmin below it
    want = np.array([-g * ((brenner_lambda(e) - 1) - 1 / e) * vx if e0 <= 1 else 0.0
                     for g, e, e0, vx in zip(gamma, floored, eps, v[:, 0])])
    got = out["accurate"] - out["paper"]
    slack = gamma * np.abs(v[:, 0]) * 1e-4 + np.abs(out["paper"]) * 1e-13
    assert np.all(np.abs(got - want) <= slack), np.max(np.abs(got - want) / slack)
    assert np.max(np.abs(want) / (np.abs(out["paper"]) + 1e-300)) > 0.01


def test_accurate_wall_lone_approach_matches_solve_ivp(tmp_path):
    """A lone overdamped 5-um sphere from h0 = R to deposit freeze at hmin = 1e-3 R under fix
    epd/integrate with `wall_resistance accurate`: the deposition time matches solve_ivp of
    lambda(h) dh/dt = -v_inf (Brenner's series above) to 5e-4 (6e-5 measured at xfrac 0.02, 3.4e-4
    at 0.05: second order), and differs from the paper's
    closed form [(h0 - h) + R ln(h0/h)]/v_inf by more than 2 % (3.3 %)."""
    R = 5e-6
    h0, hmin = R, 1e-3 * R
    write_sphere_data(tmp_path / "data.txt", ((0.0, 100 * R), (-10 * R, 10 * R),
                                              (-10 * R, 10 * R)),
                      [R], 2500.0, [[R + h0, 0.0, 0.0]],
                      v=[[-V_INF / brenner_lambda(h0 / R), 0.0, 0.0]])
    integrate = (f"fix int all epd/integrate adapt 0.02 1e-12 1e3 deposit freeze hmin {fmt(hmin)}"
                 "\nvariable ndep equal f_int\nfix stop all halt 1 v_ndep >= 1 error continue\n"
                 "timestep 1e-6\n")
    deck = field_deck("accurate", steps="run 100000\nwrite_dump all custom final.txt id x f_int "
                      "modify format float %.17g\n", integrate=integrate)
    deck = deck.replace("dump d all custom 1", "dump d all custom 100000")
    run_lammps(deck, tmp_path)
    tdep = read_dump(tmp_path / "final.txt")[-1]["f_int"][0]

    def rhs(_, y):
        return [-V_INF / (brenner_lambda(y[0] / R) if y[0] <= R else 1.0)]
    hit = lambda _, y: y[0] - hmin  # noqa: E731
    hit.terminal = True
    sol = solve_ivp(rhs, (0.0, 1e6), [h0], events=hit, rtol=1e-10, atol=1e-3 * hmin,
                    method="LSODA")
    t_ref = sol.t_events[0][0]
    assert tdep == pytest.approx(t_ref, rel=5e-4), (tdep, t_ref)
    t_paper = ((h0 - hmin) + R * math.log(h0 / hmin)) / V_INF
    assert abs(t_ref / t_paper - 1) > 0.02, (tdep, t_ref, t_paper)  # 3.3 %: ten times the tolerance


def test_accurate_pair_approach_to_deposited_sphere(tmp_path):
    """A 5-um sphere driven by the field onto a deposited 10-um sphere (lam = 0.5) under fix
    epd/integrate with `resistance accurate`, from h0 = 1.2 max R (outside the cut-off, through
    the taper) to deposit freeze at 5 nm: the deposition time matches the quadrature of
    (6 pi mu R2 + beta(h)) / (6 pi mu R2 v_inf) dh with beta of the J&O reference above, to 2e-4
    (1.4e-5 measured), and differs from the same with Eq 17 by more than 2 % (7.4 %)."""
    r1, r2, hdep = 10e-6, 5e-6, 5e-9
    h0 = 1.2 * r1
    x1 = r1 + 0.5 * hdep                           # within hmin of the electrode: deposited
    box = ((0.0, 20 * r1), (-5 * r1, 5 * r1), (-5 * r1, 5 * r1))
    write_sphere_data(tmp_path / "data.txt", box, [r1, r2], 2500.0,
                      [[x1, 0, 0], [x1 + r1 + r2 + h0, 0, 0]], v=[[0, 0, 0], [-V_INF, 0, 0]])
    deck = f"""units si
atom_style sphere
atom_modify map array
boundary f p p
comm_modify vel yes
read_data data.txt
neighbor 5e-6 bin
neigh_modify every 1 delay 0 check yes
pair_style epd/lubricate {fmt(MU)} resistance accurate
pair_coeff * *
fix epd all epd/field efield {fmt(E_FIELD)} 0 0 zeta {fmt(ZETA)} viscosity {fmt(MU)} \
permittivity {fmt(EPS_R)} wall xlo 0.0
fix int all epd/integrate adapt 0.02 1e-12 1e3 deposit freeze hmin {fmt(hdep)} log dep.log
variable ndep equal f_int
fix stop all halt 1 v_ndep >= 2 error continue
timestep 1e-6
run 100000
"""
    run_lammps(deck, tmp_path)
    rows = [ln.split() for ln in (tmp_path / "dep.log").read_text().splitlines()
            if not ln.startswith("#")]
    assert [(int(r[1]), int(r[6])) for r in rows] == [(1, -1), (2, 1)], rows
    tdep = float(rows[1][0])
    gamma = 6 * math.pi * MU * r2
    xs, ws = np.polynomial.legendre.leggauss(64)

    def quadrature(beta):
        edges = np.linspace(math.log(hdep), math.log(h0), 61)
        total = 0.0
        for lo, hi in zip(edges[:-1], edges[1:]):
            h = np.exp(0.5 * (hi - lo) * xs + 0.5 * (hi + lo))
            b = np.array([beta(g) if g <= r1 else 0.0 for g in h])
            total += 0.5 * (hi - lo) * np.sum(ws * (gamma + b) / (gamma * V_INF) * h)
        return total
    t_ref = quadrature(lambda g: accurate_pair_resistance(r1, r2, g))
    rr = 2 * r1 * r2 / (r1 + r2)
    t_eq17 = quadrature(lambda g: 3 * math.pi * MU * rr ** 2 / (2 * max(g, HMIN)))
    assert tdep == pytest.approx(t_ref, rel=2e-4), (tdep, t_ref, t_eq17)
    assert abs(t_ref / t_eq17 - 1) > 0.02, (t_ref, t_eq17)


# --- bad input --------------------------------------------------------------------------------
@pytest.mark.parametrize("line, message", [
    ("pair_style epd/lubricate 1e-3 resistance exact",
     "Pair style epd/lubricate resistance must be paper or accurate, got exact"),
    ("pair_style epd/lubricate 1e-3 resistance",
     "resistance expects paper or accurate"),
    ("fix f all epd/field efield 1 0 0 zeta 1e-3 viscosity 1e-3 permittivity 78 "
     "wall_resistance fast",
     "Fix epd/field wall_resistance must be paper or accurate, got fast"),
])
def test_bad_resistance_keyword(line, message, tmp_path):
    deck = ("units si\natom_style sphere\nregion b block 0 1e-4 0 1e-4 0 1e-4\ncreate_box 1 b\n"
            + line + "\n")
    res = run_lammps(deck, tmp_path, check=False)
    assert res.returncode != 0 and any(message in e for e in res.error_lines), res.output[-800:]
