"""Per-atom forces and energies of epd/lubricate, epd/vdw and fix epd/field against the numpy
reference (tests/epd_reference.py) and against LAMMPS built-in styles.

Every case is isolated: pairs (or single particles near walls) sit in their own cell of a grid
with 1 mm spacing, far beyond every cut-off, so one `run 0` evaluates hundreds of cases.
Coordinates and radii are multiples of a power of two (see the geometry helpers in
epd_reference), which makes the gap h = r - Ri - Rj bit-exact in any order of operations: the
only admissible difference between LAMMPS and numpy is then the rounding of the force formula
(~1e-15), far below the tolerances used here (1e-10 relative per atom unless stated).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pytest

import epd_reference as ref
from lammps_runner import read_dump, run_lammps, write_sphere_data

RTOL = 1e-10  # per-atom relative tolerance of force vectors
HALF = 7.5e-3  # the box is [-HALF, HALF]^3; |x| < ref.FINE_LIMIT keeps QUANTUM_FINE exact
BOX = ((-HALF, HALF),) * 3
SPACING = 1e-3
MU = 1.0e-3
AXES = [(1, 0, 0, 1), (0, 1, 0, 1), (0, 0, 1, 1)]


# --------------------------------------------------------------------------------------------
# case construction
# --------------------------------------------------------------------------------------------

def cell_centres(n: int) -> np.ndarray:
    """n grid cells (1 mm spacing, centred on the origin, at most 15 per axis)."""
    k = max(1, math.ceil(n ** (1 / 3) - 1e-9))
    while k**3 < n:
        k += 1
    assert k <= 13, "too many cases for the box"
    origin = -(k - 1) / 2 * SPACING
    return ref.grid_centres(n, SPACING, ref.QUANTUM, origin=(origin,) * 3)


@dataclass
class PairSet:
    """Isolated pairs: atom 2k is j (at a cell centre), atom 2k+1 is i = j + offset."""
    Ri: np.ndarray
    Rj: np.ndarray
    offset: np.ndarray  # (n, 3)
    types_i: np.ndarray
    types_j: np.ndarray
    label: list = field(default_factory=list)

    @property
    def n(self) -> int:
        return self.Ri.size

    def layout(self):
        c = cell_centres(self.n)
        x = np.empty((2 * self.n, 3))
        x[0::2] = c
        x[1::2] = c + self.offset
        R = np.empty(2 * self.n)
        R[0::2] = self.Rj
        R[1::2] = self.Ri
        t = np.empty(2 * self.n, dtype=int)
        t[0::2] = self.types_j
        t[1::2] = self.types_i
        assert np.all(np.abs(x) < ref.FINE_LIMIT)
        return x, R, t

    @property
    def gap(self) -> np.ndarray:
        r = np.sqrt(np.sum(self.offset**2, axis=1))
        return r - self.Ri - self.Rj

    def extend(self, other: "PairSet") -> "PairSet":
        return PairSet(np.concatenate([self.Ri, other.Ri]), np.concatenate([self.Rj, other.Rj]),
                       np.concatenate([self.offset, other.offset]),
                       np.concatenate([self.types_i, other.types_i]),
                       np.concatenate([self.types_j, other.types_j]),
                       self.label + other.label)


def fmt(x) -> str:
    """A number for a LAMMPS input line, round-trip exact."""
    return repr(float(x))


def log_uniform(rng, lo, hi, size=None):
    return np.exp(rng.uniform(np.log(lo), np.log(hi), size))


def random_pairs(rng, n, cutoff, hmin, ntypes=3, rmin=1e-6, rmax=1e-4,
                 directions=ref.PYTHAGOREAN_DIRECTIONS) -> PairSet:
    """Radii log-uniform in [rmin, rmax], gaps log-uniform in [hmin, cutoff max(Ri, Rj)],
    random directions with exactly computable length (quantum QUANTUM)."""
    Ri = ref.quantize(log_uniform(rng, rmin, rmax, n))
    Rj = ref.quantize(log_uniform(rng, rmin, rmax, n))
    hc = cutoff * np.maximum(Ri, Rj)
    ht = log_uniform(rng, hmin, hc)
    off = np.empty((n, 3))
    for k in range(n):
        d = directions[rng.integers(len(directions))]
        off[k], _ = ref.exact_pair_offset(Ri[k] + Rj[k] + ht[k], d, rng, ref.QUANTUM, "floor")
    ps = PairSet(Ri, Rj, off, rng.integers(1, ntypes + 1, n), rng.integers(1, ntypes + 1, n),
                 [f"random h={h:.3g}" for h in ht])
    return ps


def axis_pairs(rng, gaps, Ri=None, Rj=None, ntypes=3, rmin=1e-6, rmax=1e-4) -> PairSet:
    """Axis-aligned pairs with prescribed gaps, exact to QUANTUM_FINE (8.7e-19 m)."""
    gaps = np.asarray(gaps, dtype=float)
    n = gaps.size
    q = ref.QUANTUM_FINE
    Ri = ref.quantize(log_uniform(rng, rmin, rmax, n) if Ri is None else np.broadcast_to(Ri, n), q)
    Rj = ref.quantize(log_uniform(rng, rmin, rmax, n) if Rj is None else np.broadcast_to(Rj, n), q)
    off = np.empty((n, 3))
    for k in range(n):
        d = AXES[rng.integers(3)]
        off[k], _ = ref.exact_pair_offset(Ri[k] + Rj[k] + gaps[k], d, rng, q, "nearest")
    return PairSet(Ri, Rj, off, rng.integers(1, ntypes + 1, n), rng.integers(1, ntypes + 1, n),
                   [f"axis h={h:.6g}" for h in gaps])


def near_hmin_gaps(hmin):
    """Gaps at and around the floor, including contact and overlaps."""
    return np.array([hmin * (1 + 1e-9), hmin * (1 - 1e-9), hmin * (1 + 1e-3), hmin * (1 - 1e-3),
                     hmin * 1.5, hmin * 0.5, 1e-12, 0.0, -1e-9, -2e-8, 2 * hmin, 1.1 * hmin])


def random_velocities(rng, x, scale=1e-3, pairs=True):
    """Random velocities; for pair layouts, re-draw until |cos(v_i - v_j, n)| >= 1e-3 so the
    normal projection is well conditioned."""
    v = rng.normal(0.0, scale, x.shape)
    if pairs:
        for k in range(x.shape[0] // 2):
            n = x[2 * k + 1] - x[2 * k]
            n /= np.linalg.norm(n)
            while True:
                dv = v[2 * k + 1] - v[2 * k]
                if abs(dv @ n) >= 1e-3 * np.linalg.norm(dv):
                    break
                v[2 * k + 1] = rng.normal(0.0, scale, 3)
    return v


# --------------------------------------------------------------------------------------------
# decks
# --------------------------------------------------------------------------------------------

def header(newton="on", boundary="f f f", data="data.txt"):
    return f"""units si
atom_style sphere
atom_modify map array
boundary {boundary}
newton {newton}
comm_modify vel yes
read_data {data}
neighbor 1.0e-6 nsq
neigh_modify every 1 delay 0 check yes
"""


DUMP = """dump d all custom 1 dump.txt id type radius mass x y z vx vy vz fx fy fz {extra}
dump_modify d format float %.17g sort id
"""

THERMO = """thermo_style custom step {cols}
thermo_modify format float %.17g norm no
"""


def write_data(workdir, x, R, v, types, ntypes, density=2500.0, box=BOX):
    write_sphere_data(workdir / "data.txt", box, R, density, x, v, types, ntypes)


def lub_style(mu=MU, cutoff=None, hmin=None):
    s = f"pair_style epd/lubricate {fmt(mu)}"
    if cutoff is not None:
        s += f" cutoff {fmt(cutoff)}"
    if hmin is not None:
        s += f" hmin {fmt(hmin)}"
    return s


def vdw_style(cutoff=None, hmin=None, name="epd/vdw"):
    s = f"pair_style {name}"
    if cutoff is not None:
        s += f" cutoff {fmt(cutoff)}"
    if hmin is not None:
        s += f" hmin {fmt(hmin)}"
    return s


# Hamaker constants per type; 1-2 is set explicitly, 1-3 and 2-3 mix as sqrt(A_ii A_jj)
A_TYPES = {1: 5.0e-20, 2: 1.3e-19, 3: 2.2e-20}
A_12 = 7.7e-20


def hamaker_matrix():
    A = np.zeros((4, 4))
    for i in range(1, 4):
        for j in range(1, 4):
            A[i, j] = math.sqrt(A_TYPES[i] * A_TYPES[j])
    A[1, 2] = A[2, 1] = A_12
    return A


def vdw_coeffs():
    return "\n".join([f"pair_coeff {i} {i} {fmt(A_TYPES[i])}" for i in (1, 2, 3)]
                     + [f"pair_coeff 1 2 {fmt(A_12)}"]) + "\n"


LUB_COEFFS = "pair_coeff 1 1\npair_coeff 2 2\npair_coeff 3 3\npair_coeff 1 2\n"


# --------------------------------------------------------------------------------------------
# comparisons
# --------------------------------------------------------------------------------------------

def forces(frame):
    return np.column_stack([frame["fx"], frame["fy"], frame["fz"]])


def positions(frame):
    return np.column_stack([frame["x"], frame["y"], frame["z"]])


def velocities(frame):
    return np.column_stack([frame["vx"], frame["vy"], frame["vz"]])


def assert_forces_close(f_lmp, f_ref, rtol=RTOL, atol_scale=None, labels=None, what="force"):
    """Per atom: |f_lmp - f_ref| <= rtol |f_ref| (+ atol_scale, a per-atom rounding scale)."""
    err = np.linalg.norm(f_lmp - f_ref, axis=1)
    tol = rtol * np.linalg.norm(f_ref, axis=1)
    if atol_scale is not None:
        tol = tol + atol_scale
    bad = np.nonzero(~(err <= tol))[0]
    if bad.size:
        lines = []
        for k in bad[:10]:
            lab = f" ({labels[k]})" if labels is not None else ""
            lines.append(f"atom {k + 1}{lab}: lammps {f_lmp[k]} ref {f_ref[k]} "
                         f"|df|/|f| = {err[k] / max(np.linalg.norm(f_ref[k]), 1e-300):.3e}")
        pytest.fail(f"{bad.size} of {len(err)} atoms: {what} differs beyond tolerance\n"
                    + "\n".join(lines))


def pair_reference_forces(ps: PairSet, x, v, kind, **kw):
    """Reference force per atom of an isolated-pair layout (kind 'lub' or 'vdw')."""
    xi, xj = x[1::2], x[0::2]
    if kind == "lub":
        Fi = ref.lubrication_pair_force(xi, xj, v[1::2], v[0::2], ps.Ri, ps.Rj, **kw)
    else:
        Fi = ref.vdw_pair_force(xi, xj, ps.Ri, ps.Rj, **kw)
    f = np.empty_like(x)
    f[1::2] = Fi
    f[0::2] = -Fi
    return f


def atom_labels(ps: PairSet):
    out = []
    for lab in ps.label:
        out += [f"j of {lab}", f"i of {lab}"]
    return out


# --------------------------------------------------------------------------------------------
# reference self-checks against the paper (no LAMMPS)
# --------------------------------------------------------------------------------------------

@pytest.mark.no_plugin
def test_reference_reproduces_paper_numbers():
    # Table 2: tau0 for rho_p = 2500, rho_f = 1000, mu = 1 cP
    tau = ref.tau0(np.array([1e-6, 5e-6, 50e-6]), 2500.0, 1e-3, 1000.0)
    np.testing.assert_allclose(tau, [0.67e-6, 16.7e-6, 1.67e-3], rtol=6e-3)  # 2-3 digits
    # Eq 3 with the paper's example: E = 100 V/m, zeta = 1 mV, eps_r = 78, mu = 1 cP
    assert ref.v_inf(100.0, 1e-3, 78.0, 1e-3) == pytest.approx(6.9e-8, rel=2e-3)
    # Eq 4 -> Eq 3 for kappa R -> infinity, and q_eff E / (6 pi mu R) = v_inf (Eqs 2, 5, 6)
    R = np.array([1e-6, 1e-5, 1e-4])
    for kappa in (None, 1e7):
        qE = ref.q_eff(R, -1e-3, 78.0, kappa) * 100.0
        np.testing.assert_allclose(qE / (6 * math.pi * 1e-3 * R),
                                   ref.v_inf(100.0, -1e-3, 78.0, 1e-3, kappa, R), rtol=1e-14)
    assert ref.v_inf(100.0, 1e-3, 78.0, 1e-3, 1e12, 1e-6) == pytest.approx(
        ref.v_inf(100.0, 1e-3, 78.0, 1e-3), rel=1e-5)


@pytest.mark.no_plugin
def test_reference_internal_consistency():
    rng = np.random.default_rng(7)
    # Eq 16 reduces to Eq 10 for equal radii
    R = log_uniform(rng, 1e-6, 1e-4, 50)
    h = log_uniform(rng, 1e-9, 1e-4, 50)
    eq10 = 32 * 5e-20 * R**6 / (3 * h**2 * (h + 4 * R) ** 2 * (h + 2 * R) ** 3)
    np.testing.assert_allclose(ref.vdw_force_magnitude(h, R, R, 5e-20, 0.0), eq10, rtol=1e-13)
    # Eq 17 with one particle at rest and equal radii is Eq 8 (head-on): ratio to drag R/4h
    beta = ref.lubrication_beta(h, R, R, 1e-3, 0.0)
    np.testing.assert_allclose(beta / (6 * math.pi * 1e-3 * R), R / (4 * h), rtol=1e-13)
    # Eq 16 = dU/dh (central differences of the Hamaker energy, step 1e-5 h)
    Ri, Rj = log_uniform(rng, 1e-6, 1e-4, (2, 50))
    h = log_uniform(rng, 1e-9, 1e-5, 50)
    d = 1e-5 * h
    fd = (ref.hamaker_energy(h + d, Ri, Rj, 1.0) - ref.hamaker_energy(h - d, Ri, Rj, 1.0)) / (2 * d)
    np.testing.assert_allclose(fd, ref.vdw_force_magnitude(h, Ri, Rj, 1.0, 0.0), rtol=1e-8)
    # Eq 24: x(t) solves Eq 22 (finite differences) and v -> v_inf
    tau, u = 1.7e-3, -6.9e-8
    t = np.linspace(0.0, 10 * tau, 101)[1:]
    dt = 1e-7 * tau
    xp = ref.free_particle_position(t + dt, 0.0, u, tau)
    xm = ref.free_particle_position(t - dt, 0.0, u, tau)
    np.testing.assert_allclose((xp - xm) / (2 * dt), ref.free_particle_velocity(t, u, tau),
                               rtol=1e-6)
    # Eq 26: the travel time makes x(t) = 0 for x0 > 0 and motion towards -x
    x0 = np.array([1e-7, 1e-5, 1e-3])
    T = ref.travel_time(x0, -u, tau)
    np.testing.assert_allclose(ref.free_particle_position(T, x0, u, tau), 0.0, atol=1e-18)


# --------------------------------------------------------------------------------------------
# epd/lubricate
# --------------------------------------------------------------------------------------------

LUB_SETTINGS = [
    dict(mu=MU, cutoff=None, hmin=None),  # defaults: cutoff 1.0, hmin 4e-10
    dict(mu=2.7e-3, cutoff=0.65, hmin=1.3e-9),
]


@pytest.mark.parametrize("settings", LUB_SETTINGS, ids=["defaults", "custom"])
def test_lubricate_random_pairs(workdir, settings):
    """>= 200 random isolated pairs + gaps at the hmin floor: per-atom force vectors equal
    Eq 17/18 (cut-off Eq 20, floor hmin) to 1e-10 relative; F_j = -F_i exactly."""
    rng = np.random.default_rng(1001)
    cutoff = 1.0 if settings["cutoff"] is None else settings["cutoff"]
    hmin = ref.HMIN_DEFAULT if settings["hmin"] is None else settings["hmin"]
    ps = random_pairs(rng, 220, cutoff, hmin).extend(axis_pairs(rng, near_hmin_gaps(hmin)))
    x, R, t = ps.layout()
    v = random_velocities(rng, x)
    write_data(workdir, x, R, v, t, 3)
    deck = (header() + lub_style(**settings) + "\n" + LUB_COEFFS + DUMP.format(extra="")
            + "run 0\n")
    run_lammps(deck, workdir)
    fr = read_dump(workdir / "dump.txt")[0]
    np.testing.assert_array_equal(positions(fr), x)
    np.testing.assert_array_equal(velocities(fr), v)
    f_ref = pair_reference_forces(ps, x, v, "lub", mu=settings["mu"], cutoff=cutoff, hmin=hmin)
    assert np.all(np.linalg.norm(f_ref, axis=1) > 0)
    f = forces(fr)
    assert_forces_close(f, f_ref, labels=atom_labels(ps))
    np.testing.assert_allclose(f[0::2], -f[1::2], rtol=1e-15, atol=0)


@pytest.mark.parametrize("cutoff", [None, 0.45, 1.6])
def test_lubricate_cutoff_edge(workdir, cutoff):
    """Gap = c max(Ri,Rj) (1 + 1e-9): force exactly zero; (1 - 1e-9): the Eq 17 force."""
    rng = np.random.default_rng(1002)
    c = 1.0 if cutoff is None else cutoff
    n = 24
    Ri = ref.quantize(log_uniform(rng, 1e-6, 1e-4, n), ref.QUANTUM_FINE)
    Rj = ref.quantize(log_uniform(rng, 1e-6, 1e-4, n), ref.QUANTUM_FINE)
    hc = c * np.maximum(Ri, Rj)
    gaps = np.concatenate([hc * (1 + 1e-9), hc * (1 - 1e-9)])
    ps = axis_pairs(rng, gaps, np.tile(Ri, 2), np.tile(Rj, 2))
    x, R, t = ps.layout()
    v = random_velocities(rng, x)
    write_data(workdir, x, R, v, t, 3)
    run_lammps(header() + lub_style(MU, cutoff) + "\n" + LUB_COEFFS + DUMP.format(extra="")
               + "run 0\n", workdir)
    f = forces(read_dump(workdir / "dump.txt")[0])
    out = np.arange(2 * n)  # atoms of the first n pairs
    assert np.all(f[out] == 0.0), "force beyond the cut-off"
    f_ref = pair_reference_forces(ps, x, v, "lub", mu=MU, cutoff=c)
    assert np.all(np.linalg.norm(f_ref[2 * n:], axis=1) > 0)
    assert_forces_close(f[2 * n:], f_ref[2 * n:])


@pytest.mark.parametrize("equal_radii", [True, False], ids=["equal", "unequal"])
def test_lubricate_matches_lubricate_poly(workdir, equal_radii):
    """Built-in cross-check: pair_style lubricate/poly mu 0 0 cutinner cutoff (flaglog 0,
    flagfld 0, zero spin, newton off) gives 6 pi mu (RiRj/(Ri+Rj))^2 (v.n)/h = 3 pi mu Rr^2/(2h),
    the same squeeze force as Eq 17/18. Gaps from 1e-9 m (above lubricate/poly's inner cut,
    which is a centre distance set to 1e-12 m here, and above hmin) to the Eq 20 cut-off.
    Per-atom agreement 1e-10 relative. For unequal radii flaglog 0 is still symmetric."""
    rng = np.random.default_rng(1003)
    n = 200
    if equal_radii:
        R0 = ref.quantize(23.5e-6)
        Ri = Rj = np.full(n, R0)
    else:
        Ri = ref.quantize(log_uniform(rng, 1e-6, 1e-4, n))
        Rj = ref.quantize(log_uniform(rng, 1e-6, 1e-4, n))
    ht = log_uniform(rng, 1e-9, np.maximum(Ri, Rj))
    off = np.array([ref.exact_pair_offset(Ri[k] + Rj[k] + ht[k],
                                          ref.PYTHAGOREAN_DIRECTIONS[rng.integers(22)], rng,
                                          ref.QUANTUM, "floor")[0] for k in range(n)])
    ps = PairSet(Ri, Rj, off, np.ones(n, int), np.ones(n, int))
    assert np.all(ps.gap > 5e-10)
    x, R, t = ps.layout()
    v = random_velocities(rng, x)
    write_data(workdir, x, R, v, t, 1)
    runs = {
        "epd": lub_style(MU) + "\npair_coeff * *\n",
        "poly": f"pair_style lubricate/poly {fmt(MU)} 0 0 1e-12 5e-4\npair_coeff * *\n",
    }
    f = {}
    for name, style in runs.items():
        sub = workdir / name
        sub.mkdir()
        (sub / "data.txt").write_text((workdir / "data.txt").read_text())
        run_lammps(header(newton="off") + style + DUMP.format(extra="") + "run 0\n", sub)
        f[name] = forces(read_dump(sub / "dump.txt")[0])
    f_ref = pair_reference_forces(ps, x, v, "lub", mu=MU)
    assert_forces_close(f["poly"], f_ref, what="lubricate/poly vs numpy")
    assert_forces_close(f["epd"], f["poly"], what="epd/lubricate vs lubricate/poly")


# --------------------------------------------------------------------------------------------
# epd/vdw
# --------------------------------------------------------------------------------------------

VDW_SETTINGS = [
    dict(cutoff=None, hmin=None),
    dict(cutoff=0.8, hmin=7.5e-10),
]


@pytest.mark.parametrize("settings", VDW_SETTINGS, ids=["defaults", "custom"])
def test_vdw_random_pairs(workdir, settings):
    """>= 200 random isolated pairs + gaps at the floor (incl. contact and overlap), three types
    with explicit (1-1, 2-2, 3-3, 1-2) and mixed (sqrt(A_ii A_jj): 1-3, 2-3) Hamaker constants:
    per-atom forces equal Eq 16 (attractive, floor hmin, cut-off Eq 20) to 1e-10 relative."""
    rng = np.random.default_rng(2001)
    cutoff = 1.0 if settings["cutoff"] is None else settings["cutoff"]
    hmin = ref.HMIN_DEFAULT if settings["hmin"] is None else settings["hmin"]
    ps = random_pairs(rng, 220, cutoff, hmin).extend(axis_pairs(rng, near_hmin_gaps(hmin)))
    x, R, t = ps.layout()
    write_data(workdir, x, R, np.zeros_like(x), t, 3)
    run_lammps(header() + vdw_style(**settings) + "\n" + vdw_coeffs() + DUMP.format(extra="")
               + "run 0\n", workdir)
    f = forces(read_dump(workdir / "dump.txt")[0])
    A = hamaker_matrix()[ps.types_i, ps.types_j]
    f_ref = pair_reference_forces(ps, x, None, "vdw", A=A, cutoff=cutoff, hmin=hmin)
    assert np.all(np.linalg.norm(f_ref, axis=1) > 0)
    assert_forces_close(f, f_ref, labels=atom_labels(ps))
    # attraction: the force on i points from i towards j
    assert np.all(np.sum(f[1::2] * ps.offset, axis=1) < 0)


@pytest.mark.parametrize("cutoff", [None, 0.45, 1.6])
def test_vdw_cutoff_edge(workdir, cutoff):
    """Gap = c max(Ri,Rj)(1 + 1e-9): zero force and zero energy; (1 - 1e-9): Eq 16 force and
    the Hamaker energy (per atom, compute pe/atom)."""
    rng = np.random.default_rng(2002)
    c = 1.0 if cutoff is None else cutoff
    n = 24
    Ri = ref.quantize(log_uniform(rng, 1e-6, 1e-4, n), ref.QUANTUM_FINE)
    Rj = ref.quantize(log_uniform(rng, 1e-6, 1e-4, n), ref.QUANTUM_FINE)
    hc = c * np.maximum(Ri, Rj)
    ps = axis_pairs(rng, np.concatenate([hc * (1 + 1e-9), hc * (1 - 1e-9)]), np.tile(Ri, 2),
                    np.tile(Rj, 2))
    x, R, t = ps.layout()
    write_data(workdir, x, R, np.zeros_like(x), t, 3)
    run_lammps(header() + vdw_style(cutoff) + "\n" + vdw_coeffs()
               + "compute pe all pe/atom pair\n" + DUMP.format(extra="c_pe") + "run 0\n",
               workdir)
    fr = read_dump(workdir / "dump.txt")[0]
    f = forces(fr)
    assert np.all(f[: 2 * n] == 0.0), "force beyond the cut-off"
    assert np.all(fr["c_pe"][: 2 * n] == 0.0), "energy beyond the cut-off"
    A = hamaker_matrix()[ps.types_i, ps.types_j]
    f_ref = pair_reference_forces(ps, x, None, "vdw", A=A, cutoff=c)
    assert np.all(np.linalg.norm(f_ref[2 * n:], axis=1) > 0)
    assert_forces_close(f[2 * n:], f_ref[2 * n:])
    U = ref.vdw_pair_energy(ps.gap, ps.Ri, ps.Rj, A, c)[n:]
    assert np.all(U < 0)
    cond = ref.hamaker_energy_condition(ps.gap, ps.Ri, ps.Rj)[n:]
    np.testing.assert_array_equal(fr["c_pe"][2 * n::2], fr["c_pe"][2 * n + 1::2])
    e_lmp = 2 * fr["c_pe"][2 * n::2]
    assert np.all(np.abs(e_lmp - U) <= (RTOL + 1e-15 * cond) * np.abs(U))


def vdw_energy_cases(rng, hmin=ref.HMIN_DEFAULT):
    """Axis-aligned pairs over the whole gap range incl. below hmin (linear continuation)."""
    n = 120
    Ri = log_uniform(rng, 1e-6, 1e-4, n)
    Rj = log_uniform(rng, 1e-6, 1e-4, n)
    gaps = log_uniform(rng, hmin, np.maximum(Ri, Rj))
    gaps = np.concatenate([gaps, near_hmin_gaps(hmin)])
    Ri = np.concatenate([Ri, log_uniform(rng, 1e-6, 1e-4, 12)])
    Rj = np.concatenate([Rj, log_uniform(rng, 1e-6, 1e-4, 12)])
    return axis_pairs(rng, gaps, Ri, Rj)


@pytest.mark.parametrize("shift", [False, True], ids=["noshift", "shift"])
def test_vdw_energy_matches_hamaker(workdir, shift):
    """The tallied energy is the Hamaker sphere-sphere energy (continued linearly below hmin),
    per pair from compute() (compute pe/atom: U/2 on each atom), in total (thermo evdwl and pe),
    and from single() (compute pair/local eng). With pair_modify shift yes, U(c max(Ri,Rj)) is
    subtracted per pair. Tolerance per pair: (1e-10 + 1e-15 cond) |U|, cond = the condition
    number of the spec's formula (<= ~1e4 here, so effectively 1e-10)."""
    rng = np.random.default_rng(2003)
    ps = vdw_energy_cases(rng)
    x, R, t = ps.layout()
    write_data(workdir, x, R, np.zeros_like(x), t, 3)
    deck = (header() + vdw_style() + "\n" + vdw_coeffs()
            + ("pair_modify shift yes\n" if shift else "")
            + "compute pe all pe/atom pair\n"
            + "compute pl all pair/local dist eng\n"
            + "dump pl all local 1 pairs.txt c_pl[1] c_pl[2]\n"
            + "dump_modify pl format float %.17g\n"
            + DUMP.format(extra="c_pe") + THERMO.format(cols="pe evdwl") + "run 0\n")
    res = run_lammps(deck, workdir)
    fr = read_dump(workdir / "dump.txt")[0]
    A = hamaker_matrix()[ps.types_i, ps.types_j]
    h = ps.gap
    U = ref.vdw_pair_energy(h, ps.Ri, ps.Rj, A, shift=shift)
    Uh = ref.vdw_pair_energy(h, ps.Ri, ps.Rj, A)
    tol = RTOL * np.abs(U) + 1e-15 * np.abs(Uh) * ref.hamaker_energy_condition(
        np.maximum(h, ref.HMIN_DEFAULT), ps.Ri, ps.Rj)
    if shift:
        hc = np.maximum(ps.Ri, ps.Rj)
        tol += 1e-15 * np.abs(ref.hamaker_energy(hc, ps.Ri, ps.Rj, A)) * (
            1 + ref.hamaker_energy_condition(hc, ps.Ri, ps.Rj))
    np.testing.assert_array_equal(fr["c_pe"][0::2], fr["c_pe"][1::2])
    e_atom = 2 * fr["c_pe"][1::2]
    bad = np.nonzero(~(np.abs(e_atom - U) <= tol))[0]
    assert bad.size == 0, [(ps.label[k], e_atom[k], U[k]) for k in bad[:10]]
    th = res.thermo()
    total = U.sum()
    assert abs(th["E_vdwl"][0] - total) <= RTOL * np.abs(U).sum()
    assert abs(th["PotEng"][0] - total) <= RTOL * np.abs(U).sum()
    # single(): compute pair/local, matched to the pairs by their (unique, exact) distance
    loc = np.loadtxt(workdir / "pairs.txt", skiprows=9, ndmin=2)
    assert loc.shape[0] == ps.n
    r = np.sqrt(np.sum(ps.offset**2, axis=1))
    order = np.argsort(r)
    assert np.all(np.diff(r[order]) > 0)
    loc = loc[np.argsort(loc[:, 0])]
    np.testing.assert_array_equal(loc[:, 0], r[order])
    e_single = loc[:, 1]
    assert np.all(np.abs(e_single - U[order]) <= tol[order])


def test_vdw_force_is_minus_energy_gradient(workdir):
    """F = -dU/dr: central differences of LAMMPS's own per-pair energies (three isolated copies
    of each pair at h - d, h, h + d, d = 1e-4 h, exact geometry) reproduce the LAMMPS force at h.
    Tolerance per pair: 2 x the truncation error (d^2 U'''/(6 U') ~ 1e-8, measured on the
    accurate reference) + the rounding error (4 ulp x condition number of the energy formula
    x |U| / (2 d F)) + 1e-9; every tolerance must stay below 1e-6. Below hmin (linear
    continuation) the difference quotient equals the constant force F(hmin).
    """
    rng = np.random.default_rng(2004)
    n = 60
    Ri = log_uniform(rng, 1e-6, 1e-4, n)
    Rj = log_uniform(rng, 1e-6, 1e-4, n)
    h0 = log_uniform(rng, 2e-9, 0.9 * np.maximum(Ri, Rj))
    h0[:4] = [3e-10, 2e-10, 1e-10, 3.5e-10]  # below hmin = 4e-10 (h0 + d stays below)
    q = ref.QUANTUM_FINE
    h0 = ref.quantize(h0, q)
    d = ref.quantize(1e-4 * h0, q)
    gaps = np.concatenate([h0 - d, h0, h0 + d])
    ps = axis_pairs(rng, gaps, np.tile(Ri, 3), np.tile(Rj, 3), ntypes=1)
    # the quantised gaps really are h0 - d, h0, h0 + d
    g = ps.gap
    np.testing.assert_array_equal(g[n:2 * n] - g[:n], d)
    np.testing.assert_array_equal(g[2 * n:] - g[n:2 * n], d)
    x, R, t = ps.layout()
    write_data(workdir, x, R, np.zeros_like(x), t, 1)
    run_lammps(header() + vdw_style() + "\npair_coeff 1 1 5e-20\n"
               + "compute pe all pe/atom pair\n" + DUMP.format(extra="c_pe") + "run 0\n",
               workdir)
    fr = read_dump(workdir / "dump.txt")[0]
    U = 2 * fr["c_pe"][1::2]
    Um, U0, Up = U[:n], U[n:2 * n], U[2 * n:]
    fd = (Up - Um) / (2 * d)  # dU/dh = magnitude of the attraction
    f = forces(fr)[1::2][n:2 * n]  # force on i at h0
    # F_i = -dU/dr n (n from j to i): i.e. |F| = dU/dh directed towards j
    fmag = -np.sum(f * ps.offset[n:2 * n], axis=1) / np.linalg.norm(ps.offset[n:2 * n], axis=1)
    np.testing.assert_allclose(np.linalg.norm(f, axis=1), np.abs(fmag), rtol=1e-14)
    # truncation error of the difference quotient, measured on the (accurate) reference,
    # and rounding error of LAMMPS energies evaluated by the spec's formula (cond ulp each)
    fd_ref = (ref.vdw_pair_energy(h0 + d, Ri, Rj, 5e-20)
              - ref.vdw_pair_energy(h0 - d, Ri, Rj, 5e-20)) / (2 * d)
    F_ref = ref.vdw_force_magnitude(h0, Ri, Rj, 5e-20)
    trunc = np.abs(fd_ref / F_ref - 1)
    cond = ref.hamaker_energy_condition(np.maximum(h0, ref.HMIN_DEFAULT), Ri, Rj)
    rounding = 4e-16 * cond * np.abs(U0) / (2 * d * F_ref)
    tol = 2 * trunc + rounding + 1e-9
    assert np.all(tol < 1e-6), "finite-difference test would not be sharp"
    assert np.all(trunc[:4] < 1e-10)  # linear below hmin: only rounding (eps h / d)
    np.testing.assert_array_less(np.abs(fd / fmag - 1), tol)
    np.testing.assert_allclose(fmag, F_ref, rtol=RTOL)


# radii per type for the colloid comparison (colloid is per type; ratio <= 36, see below)
COLLOID_RADII = {1: 2.5e-6, 2: 7.0e-6, 3: 18e-6, 4: 45e-6, 5: 90e-6}


def test_vdw_matches_colloid(workdir):
    """Built-in cross-check: pair_style colloid, LARGE_LARGE form (d1, d2 = the diameters),
    A12 = A_H: its attractive part is -(A/6)[2a1a2/(r^2-(a1+a2)^2) + 2a1a2/(r^2-(a1-a2)^2)
    + ln((r^2-(a1+a2)^2)/(r^2-(a1-a2)^2))], i.e. the same Hamaker energy (A12 is A_H itself,
    no 4 pi^2 or 36 factor). Its repulsive part scales as A sigma^6 / h^7 relative to the
    attraction's A R / h^2: with sigma = 1e-20 m it is < (sigma/h)^6 ~ 1e-63 relative, far
    below double rounding, so colloid is exact Hamaker here. Colloid's own formula cancels
    for unequal radii at large gaps: emulated in double it errs by <= 3e-12 for radius ratios
    <= 36 at exact gaps, so 1e-10 relative per atom stands. Energies compared per atom too."""
    rng = np.random.default_rng(2005)
    types = list(COLLOID_RADII)
    R_t = {k: ref.quantize(v) for k, v in COLLOID_RADII.items()}
    A_t = {1: 5e-20, 2: 8e-20, 3: 3e-20, 4: 1.1e-19, 5: 6e-20}
    specs = []
    for a in types:
        for b in types:
            if b < a:
                continue
            for _ in range(14):
                specs.append((a, b))
    n = len(specs)
    ti = np.array([s[0] for s in specs])
    tj = np.array([s[1] for s in specs])
    Ri = np.array([R_t[k] for k in ti])
    Rj = np.array([R_t[k] for k in tj])
    ht = log_uniform(rng, 6e-10, np.maximum(Ri, Rj))
    off = np.array([ref.exact_pair_offset(Ri[k] + Rj[k] + ht[k],
                                          ref.PYTHAGOREAN_DIRECTIONS[rng.integers(22)], rng,
                                          ref.QUANTUM, "floor")[0] for k in range(n)])
    ps = PairSet(Ri, Rj, off, ti, tj)
    assert n >= 200 and np.all(ps.gap > ref.HMIN_DEFAULT)
    x, R, t = ps.layout()
    write_data(workdir, x, R, np.zeros_like(x), t, len(types))
    A = {(a, b): math.sqrt(A_t[a] * A_t[b]) for a in types for b in types if a <= b}
    epd = "pair_style epd/vdw\n" + "".join(
        f"pair_coeff {a} {b} {fmt(A[a, b])}\n" for (a, b) in A)
    col = "pair_style colloid 1.0\n" + "".join(
        f"pair_coeff {a} {b} {fmt(A[a, b])} 1e-20 {fmt(2 * R_t[a])} {fmt(2 * R_t[b])} "
        f"{fmt(R_t[a] + R_t[b] + max(R_t[a], R_t[b]) * 1.001)}\n" for (a, b) in A)
    out = {}
    for name, style in {"epd": epd, "colloid": col}.items():
        sub = workdir / name
        sub.mkdir()
        (sub / "data.txt").write_text((workdir / "data.txt").read_text())
        run_lammps(header() + style + "compute pe all pe/atom pair\n"
                   + DUMP.format(extra="c_pe") + "run 0\n", sub)
        out[name] = read_dump(sub / "dump.txt")[0]
    Aij = np.array([A[a, b] for a, b in zip(ti, tj)])
    f_ref = pair_reference_forces(ps, x, None, "vdw", A=Aij)
    assert_forces_close(forces(out["colloid"]), f_ref, what="colloid vs numpy")
    assert_forces_close(forces(out["epd"]), forces(out["colloid"]),
                        what="epd/vdw vs colloid")
    U_ref = ref.vdw_pair_energy(ps.gap, Ri, Rj, Aij)
    cond = ref.hamaker_energy_condition(ps.gap, Ri, Rj)
    for name in out:
        e = 2 * out[name]["c_pe"][1::2]
        assert np.all(np.abs(e - U_ref) <= (RTOL + 1e-15 * cond) * np.abs(U_ref)), name


# --------------------------------------------------------------------------------------------
# fix epd/field
# --------------------------------------------------------------------------------------------

FIELD_COMMON = dict(efield=(2.0e4, -5.0e3, 1.0e4), zeta=-0.04, viscosity=1.2e-3,
                    permittivity=78.5)

FIELD_SETTINGS = {
    "eq6_buoyancy_6walls": dict(kappa=2.0e8, gravity=(0.4, -1.3, -9.81), fluid_density=1000.0,
                                faces=("xlo", "xhi", "ylo", "yhi", "zlo", "zhi"),
                                wall_cutoff=None, wall_hmin=None, boundary="f f f"),
    "eq7_gravity_3walls": dict(kappa=None, gravity=(0.0, 0.0, -9.81), fluid_density=0.0,
                               faces=("xlo", "xhi", "zhi"), wall_cutoff=0.6, wall_hmin=2e-9,
                               boundary="f p f"),
    "eq6_small_kR_nogravity": dict(kappa=5.0e6, gravity=(0.0, 0.0, 0.0), fluid_density=1200.0,
                                   faces=("ylo", "zlo"), wall_cutoff=1.7, wall_hmin=None,
                                   boundary="p f f"),
}


def field_fix_command(s, fix_id="F"):
    e = s.get("efield", FIELD_COMMON["efield"])
    cmd = (f"fix {fix_id} all epd/field efield {fmt(e[0])} {fmt(e[1])} {fmt(e[2])} "
           f"zeta {fmt(s.get('zeta', FIELD_COMMON['zeta']))} "
           f"viscosity {fmt(s.get('viscosity', FIELD_COMMON['viscosity']))} "
           f"permittivity {fmt(s.get('permittivity', FIELD_COMMON['permittivity']))}")
    if s.get("kappa") is not None:
        cmd += f" kappa {fmt(s['kappa'])}"
    g = s.get("gravity", (0.0, 0.0, 0.0))
    if any(g):
        cmd += f" gravity {fmt(g[0])} {fmt(g[1])} {fmt(g[2])}"
    if s.get("fluid_density"):
        cmd += f" fluid_density {fmt(s['fluid_density'])}"
    for face in s.get("faces", ()):
        cmd += f" wall {face} {fmt(wall_coord(face))}"
    if s.get("wall_cutoff") is not None:
        cmd += f" wall_cutoff {fmt(s['wall_cutoff'])}"
    if s.get("wall_hmin") is not None:
        cmd += f" wall_hmin {fmt(s['wall_hmin'])}"
    return cmd + "\n"


def wall_coord(face):
    """Walls sit on the box faces (exact multiples of QUANTUM_FINE)."""
    return ref.quantize(-HALF if face.endswith("lo") else HALF, ref.QUANTUM_FINE)


def place_at_wall(x, R, face, h):
    """Move x[axis] so that the particle has gap h to `face`."""
    w = ref.Wall(face, wall_coord(face))
    x[w.axis] = w.coord + w.sign * (R + h)
    return x


def field_cases(rng, faces, wall_cutoff, wall_hmin, n_bulk=60, n_edge=16):
    """Particles in the bulk (far from walls), near one wall (gaps log-uniform from
    wall_hmin/3 to 1.2 c R, i.e. also below the floor and beyond the cut-off) and near two
    walls at once (an edge). Coordinates exact multiples of QUANTUM_FINE."""
    q = ref.QUANTUM_FINE
    n_per_face = max(30, 160 // max(1, len(faces)))
    xs, Rs, labels = [], [], []
    lattice = np.arange(-5, 6) * SPACING  # bulk and along-wall positions, >= 2.5 mm from walls
    cells = [(a, b, c) for a in lattice for b in lattice for c in lattice]
    for k in rng.choice(len(cells), n_bulk, replace=False):
        xs.append(np.array(cells[k]))
        Rs.append(log_uniform(rng, 1e-6, 1e-4))
        labels.append("bulk")
    along = [(a, b) for a in lattice for b in lattice]
    for face in faces:
        ax = ref.WALL_NORMALS[face][0]
        other = [d for d in range(3) if d != ax]
        for k in rng.choice(len(along), n_per_face, replace=False):
            R = ref.quantize(log_uniform(rng, 1e-6, 1e-4), q)
            x = np.zeros(3)
            x[other] = along[k]
            h = ref.quantize(log_uniform(rng, wall_hmin / 3, 1.2 * wall_cutoff * R), q)
            xs.append(place_at_wall(x, R, face, h))
            Rs.append(R)
            labels.append(f"{face} h={h:.3g}")
    pairs = [(a, b) for a in faces for b in faces
             if ref.WALL_NORMALS[a][0] < ref.WALL_NORMALS[b][0]]
    for e in range(n_edge if pairs else 0):
        fa, fb = pairs[e % len(pairs)]
        R = ref.quantize(log_uniform(rng, 1e-6, 1e-4), q)
        x = np.zeros(3)
        free = ({0, 1, 2} - {ref.WALL_NORMALS[fa][0], ref.WALL_NORMALS[fb][0]}).pop()
        x[free] = lattice[e % len(lattice)]
        ha, hb = ref.quantize(log_uniform(rng, wall_hmin, wall_cutoff * R, 2), q)
        place_at_wall(x, R, fa, ha)
        place_at_wall(x, R, fb, hb)
        xs.append(x)
        Rs.append(R)
        labels.append(f"edge {fa} {fb}")
    x = ref.quantize(np.array(xs), q)
    R = ref.quantize(np.array(Rs), q)
    return x, R, labels


def field_reference(s, fr, other_forces=None):
    walls = [ref.Wall(face, wall_coord(face)) for face in s.get("faces", ())]
    return ref.field_fix_forces(
        positions(fr), velocities(fr), fr["radius"], fr["mass"],
        efield=s.get("efield", FIELD_COMMON["efield"]), zeta=s.get("zeta", FIELD_COMMON["zeta"]),
        viscosity=s.get("viscosity", FIELD_COMMON["viscosity"]),
        permittivity=s.get("permittivity", FIELD_COMMON["permittivity"]),
        kappa=s.get("kappa"), gravity=s.get("gravity", (0.0, 0.0, 0.0)),
        fluid_density=s.get("fluid_density", 0.0), walls=walls,
        wall_cutoff=1.0 if s.get("wall_cutoff") is None else s["wall_cutoff"],
        wall_hmin=ref.HMIN_DEFAULT if s.get("wall_hmin") is None else s["wall_hmin"],
        other_forces=other_forces)


def parts_scale(res: ref.FieldFixResult, extra=None):
    """Per-atom sum of the magnitudes of the summed parts (rounding scale of the total)."""
    s = sum(np.linalg.norm(p, axis=1) for p in (res.field, res.drag, res.gb, res.wall))
    if extra is not None:
        s = s + np.linalg.norm(extra, axis=1)
    return s


FIX_VECTOR = " ".join(f"f_F[{k}]" for k in range(1, 14))


@pytest.mark.parametrize("name", list(FIELD_SETTINGS))
def test_field_random_particles(workdir, name):
    """fix epd/field on ~250 particles (bulk, near one wall, near two walls): per-atom force =
    [q_eff E (Eq 6 or 7) - 6 pi mu R v (Eq 5) + (m_p - rho_f V) g (Eq 13) + sum of walls
    (Eq 19, cut-off Eq 21, floor wall_hmin)] * m_p/(m_p + rho_f V/2) if rho_f > 0, to
    1e-10 |f| + 1e-14 sum|parts| per atom (the second term is the rounding of a sum of parts of
    different signs; 100 ulp). The 13-element global vector (sums before the rescaling;
    [13] = atoms within some wall cut-off) to 1e-12 of the sum of |parts|; [13] exactly."""
    s = FIELD_SETTINGS[name]
    rng = np.random.default_rng(3001 + list(FIELD_SETTINGS).index(name))
    wc = 1.0 if s["wall_cutoff"] is None else s["wall_cutoff"]
    wh = ref.HMIN_DEFAULT if s["wall_hmin"] is None else s["wall_hmin"]
    x, R, labels = field_cases(rng, s["faces"], wc, wh)
    n = len(R)
    assert n >= 200
    v = rng.normal(0.0, 3e-4, (n, 3))
    dens = rng.uniform(1500.0, 4000.0, n)
    write_sphere_data(workdir / "data.txt", BOX, R, dens, x, v)
    deck = (header(boundary=s["boundary"]) + field_fix_command(s) + DUMP.format(extra="")
            + THERMO.format(cols=FIX_VECTOR) + "run 0\n")
    res = run_lammps(deck, workdir)
    fr = read_dump(workdir / "dump.txt")[0]
    np.testing.assert_array_equal(positions(fr), x)
    np.testing.assert_array_equal(fr["radius"], R)
    np.testing.assert_allclose(fr["mass"], dens * ref.sphere_volume(R), rtol=1e-15)
    rr = field_reference(s, fr)
    # the case mix really covers the physics
    inside = rr.inside
    assert 50 <= np.count_nonzero(inside) < n - 50
    assert_forces_close(forces(fr), rr.force, atol_scale=1e-14 * parts_scale(rr), labels=labels)
    th = res.thermo()
    vec = np.array([th[f"f_F[{k}]"][0] for k in range(1, 14)])
    scale = np.concatenate([np.abs(p).sum(axis=0) for p in (rr.field, rr.drag, rr.gb, rr.wall)])
    err = np.abs(vec[:12] - rr.vector[:12])
    assert np.all(err <= 1e-12 * scale), (vec, rr.vector)
    assert vec[12] == rr.vector[12]


@pytest.mark.parametrize("wall_cutoff", [None, 0.35, 1.8])
def test_field_wall_cutoff_edge(workdir, wall_cutoff):
    """Wall gap = c R (1 + 1e-9): no wall force (only field + drag), not counted in f_F[13];
    c R (1 - 1e-9): the Eq 19 force is added (for normal motion it equals drag/c, so a wrong
    cut-off changes the force by O(1)), and the atom is counted."""
    rng = np.random.default_rng(3002)
    c = 1.0 if wall_cutoff is None else wall_cutoff
    faces = ("xlo", "xhi", "ylo", "yhi", "zlo", "zhi")
    q = ref.QUANTUM_FINE
    xs, Rs = [], []
    lattice = np.arange(-5, 6) * SPACING
    for sign in (+1e-9, -1e-9):
        for k in range(30):
            face = faces[k % 6]
            R = ref.quantize(log_uniform(rng, 1e-6, 1e-4), q)
            ax = ref.WALL_NORMALS[face][0]
            x = np.zeros(3)
            x[[d for d in range(3) if d != ax]] = [lattice[k % 11], lattice[(3 * k + int(sign > 0)) % 11]]
            xs.append(place_at_wall(x, R, face, ref.quantize(c * R * (1 + sign), q)))
            Rs.append(R)
    x, R = np.array(xs), np.array(Rs)
    v = rng.normal(0.0, 3e-4, x.shape)
    s = dict(kappa=None, faces=faces, wall_cutoff=wall_cutoff)
    write_sphere_data(workdir / "data.txt", BOX, R, 2500.0, x, v)
    res = run_lammps(header() + field_fix_command(s) + DUMP.format(extra="")
                     + THERMO.format(cols=FIX_VECTOR) + "run 0\n", workdir)
    fr = read_dump(workdir / "dump.txt")[0]
    rr = field_reference(s, fr)
    assert not rr.inside[:30].any() and rr.inside[30:].all()
    assert np.all(rr.wall[:30] == 0) and np.all(np.linalg.norm(rr.wall[30:], axis=1) > 0)
    f = forces(fr)
    assert_forces_close(f, rr.force, atol_scale=1e-14 * parts_scale(rr))
    # outside: exactly field + drag, bit for bit up to rounding of two terms
    np.testing.assert_allclose(f[:30], (rr.field + rr.drag)[:30], rtol=1e-13)
    th = res.thermo()
    assert th["f_F[13]"][0] == 30
    wall_sum = np.array([th[f"f_F[{k}]"][0] for k in (10, 11, 12)])
    np.testing.assert_allclose(wall_sum, rr.wall.sum(axis=0),
                               atol=1e-12 * np.abs(rr.wall).sum())


def test_field_rescales_whole_force(workdir):
    """With fluid_density > 0 the fix rescales the atom's WHOLE force (pair forces included)
    by m_p/(m_p + m_a): isolated lubricating + attracting pairs (pair_style hybrid/overlay
    epd/lubricate epd/vdw) with fix epd/field defined last. Per atom 1e-10 relative (+1e-14 of
    the sum of the magnitudes of the parts)."""
    rng = np.random.default_rng(3003)
    ps = random_pairs(rng, 60, 1.0, ref.HMIN_DEFAULT, ntypes=1)
    x, R, t = ps.layout()
    v = random_velocities(rng, x)
    dens = rng.uniform(1500.0, 4000.0, x.shape[0])
    write_sphere_data(workdir / "data.txt", BOX, R, dens, x, v)
    s = dict(kappa=1e8, gravity=(0.0, 0.0, -9.81), fluid_density=1000.0)
    deck = (header() + f"pair_style hybrid/overlay epd/lubricate {fmt(MU)} epd/vdw\n"
            "pair_coeff * * epd/lubricate\npair_coeff * * epd/vdw 5e-20\n"
            + field_fix_command(s) + DUMP.format(extra="") + "run 0\n")
    run_lammps(deck, workdir)
    fr = read_dump(workdir / "dump.txt")[0]
    f_pair = (pair_reference_forces(ps, x, v, "lub", mu=MU)
              + pair_reference_forces(ps, x, None, "vdw", A=5e-20))
    rr = field_reference(s, fr, other_forces=f_pair)
    factor = ref.added_mass_factor(fr["mass"], fr["radius"], 1000.0)
    assert np.all(factor < 0.9)  # rho_p / (rho_p + rho_f/2), rho_p <= 4000
    assert_forces_close(forces(fr), rr.force, atol_scale=1e-14 * parts_scale(rr, f_pair))
