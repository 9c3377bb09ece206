"""Independent numpy reference for the EPD model (Lavrov, AIMS Materials Science) and its
LAMMPS interface spec (pair styles epd/lubricate, epd/vdw, epd/yukawa; fix epd/field).

Written from the paper's equations and /tmp/epd_spec.md, not from the C++ sources. All
quantities are SI. Every function is vectorised: scalars or arrays broadcast in the numpy way;
vectors live in the last axis (shape (..., 3)).

Physics (paper equation numbers)
--------------------------------
- ``q_eff``                    Eq 6 (kappa given) / Eq 7 (kappa None)
- ``field_force``              Eq 2, F = q_eff E
- ``v_inf``                    Eq 3 (kappa None) / Eq 4 (kappa given)
- ``stokes_drag``              Eq 5, F = -6 pi mu R v
- ``gravity_buoyancy``         Eq 13 as a vector: (m_p - rho_f V) g
- ``added_mass``               m_a = rho_f V / 2
- ``tau0``                     Eq 25, 2 (rho_p + rho_f/2) R^2 / (9 mu)
- ``free_particle_velocity``   solution of Eq 22 (v(t) of Eq 24)
- ``free_particle_position``   Eq 24 (general form, see docstring for the sign convention)
- ``travel_time``              root of Eq 26
- ``lubrication_pair_force``   Eqs 17, 18 with the cut-off of Eq 20 and the hmin floor
- ``vdw_force_magnitude``      Eq 16 (with the hmin floor)
- ``vdw_pair_force``           Eq 16 as a vector, cut-off Eq 20
- ``hamaker_energy``           Hamaker sphere-sphere energy (dU/dh = Eq 16)
- ``vdw_pair_energy``          the spec's tallied energy: continuation below hmin, cut-off, shift
- ``yukawa_log_energy``        log of the double-layer pair energy, Eq 11 for two radii
- ``yukawa_force_magnitude``   -dU/dr of it (Eq 12 for kappa R >> 1), hmin floor
- ``yukawa_pair_force``        as a vector (repulsive), cut-off Eq 20
- ``yukawa_pair_energy``       the tallied energy: continuation below hmin, cut-off, shift
- ``wall_lubrication_force``   Eq 19 with the cut-off of Eq 21 and the hmin floor
- ``field_fix_forces``         everything fix epd/field adds, its added-mass rescaling and its
                               13-element global vector
- ``pair_forces``              brute-force (all pairs, minimum image) sum of both pair styles

Geometry helpers (for tests that want bit-exact gaps)
----------------------------------------------------
- ``QUANTUM``, ``QUANTUM_FINE``, ``quantize``, ``PYTHAGOREAN_DIRECTIONS``,
  ``exact_pair_offset``, ``grid_centres``

Conventions
-----------
- Gap h = r - Ri - Rj, n = (x_i - x_j) / r (points from j to i).
- Pair forces are returned as the force on atom i; the force on j is the negative.
- A pair acts when h <= cutoff * max(Ri, Rj) (Eq 20); the wall acts when h <= cutoff * R (Eq 21).
- hmin: the gap is replaced by max(h, hmin) in every force (the spec's floor).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
import numpy as np

EPS0 = 8.8541878128e-12  # F/m, CODATA 2018 (the value the C++ core uses)
HMIN_DEFAULT = 4e-10  # m, default hmin of both pair styles and of the fix's walls
CUTOFF_DEFAULT = 1.0

__all__ = [
    "EPS0", "HMIN_DEFAULT", "CUTOFF_DEFAULT",
    "sphere_volume", "q_eff", "field_force", "v_inf", "stokes_drag", "gravity_buoyancy",
    "added_mass", "added_mass_factor", "tau0", "terminal_velocity", "free_particle_velocity",
    "free_particle_position", "travel_time",
    "pair_geometry", "reduced_radius", "lubrication_beta", "lubrication_pair_force",
    "vdw_force_magnitude", "vdw_pair_force", "hamaker_energy", "hamaker_energy_condition",
    "vdw_energy_continued", "vdw_pair_energy",
    "yukawa_log_energy", "yukawa_log_force", "yukawa_force_magnitude", "yukawa_pair_force",
    "yukawa_pair_energy", "yukawa_eq12_force",
    "Wall", "WALL_NORMALS", "wall_gap", "wall_lubrication_force", "field_fix_forces",
    "FieldFixResult", "PairResult", "pair_forces",
    "QUANTUM", "QUANTUM_FINE", "FINE_LIMIT", "quantize", "PYTHAGOREAN_DIRECTIONS", "exact_pair_offset", "grid_centres",
]


def _a(x) -> np.ndarray:
    return np.asarray(x, dtype=float)


def _vec(x) -> np.ndarray:
    x = _a(x)
    if x.shape[-1:] != (3,):
        raise ValueError(f"expected vectors with a last axis of length 3, got shape {x.shape}")
    return x


def _dot(a, b) -> np.ndarray:
    """Row-wise dot product a.b over the last axis (x*x + y*y + z*z order)."""
    a = _vec(a)
    b = _vec(b)
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


# --------------------------------------------------------------------------------------------
# single-particle forces and scales
# --------------------------------------------------------------------------------------------

def sphere_volume(R):
    """V = 4/3 pi R^3."""
    R = _a(R)
    return 4.0 / 3.0 * math.pi * R**3


def q_eff(R, zeta, eps_r, kappa=None):
    """Effective charge (C): Eq 6 if kappa (1/m) is given, else Eq 7 (kappa R >> 1).

    Eq 6: q = 6 pi R eps0 eps_r zeta (6 + kappa R) / (9 + kappa R)
    Eq 7: q = 6 pi R eps0 eps_r zeta
    """
    R = _a(R)
    q = 6.0 * math.pi * R * EPS0 * eps_r * zeta
    if kappa is not None:
        kR = kappa * R
        q = q * (6.0 + kR) / (9.0 + kR)
    return q


def field_force(R, efield, zeta, eps_r, kappa=None):
    """Eq 2: F_field = q_eff E, shape (..., 3)."""
    return q_eff(R, zeta, eps_r, kappa)[..., None] * _vec(efield)


def v_inf(efield, zeta, eps_r, mu, kappa=None, R=None):
    """Terminal electrophoretic velocity: Eq 3 (Smoluchowski), or Eq 4 if kappa is given.

    `efield` is a scalar (one component) or a 3-vector; Eq 4 needs the radius R (scalar or
    array; with a vector field the result then has shape R.shape + (3,)).
    """
    efield = _a(efield)
    v = EPS0 * eps_r * zeta * efield / mu
    if kappa is None:
        return v
    if R is None:
        raise ValueError("Eq 4 needs the radius R")
    kR = kappa * _a(R)
    f = (6.0 + kR) / (9.0 + kR)
    return f[..., None] * v if efield.shape[-1:] == (3,) else f * v


def stokes_drag(R, v, mu):
    """Eq 5: F_d = -6 pi mu R v, shape (..., 3)."""
    return -6.0 * math.pi * mu * _a(R)[..., None] * _vec(v)


def gravity_buoyancy(m_p, R, gravity, rho_f=0.0):
    """Eq 13 as a vector: F_gb = (m_p - rho_f V) g, V = 4/3 pi R^3, shape (..., 3)."""
    return (_a(m_p) - rho_f * sphere_volume(R))[..., None] * _vec(gravity)


def added_mass(R, rho_f):
    """m_a = rho_f V / 2 (half the mass of the displaced fluid)."""
    return 0.5 * rho_f * sphere_volume(R)


def added_mass_factor(m_p, R, rho_f):
    """m_p / (m_p + m_a): the factor fix epd/field applies to an atom's whole force if rho_f > 0."""
    m_p = _a(m_p)
    if rho_f <= 0.0:
        return np.ones_like(m_p)
    return m_p / (m_p + added_mass(R, rho_f))


def tau0(R, rho_p, mu, rho_f=0.0):
    """Eq 25: characteristic speed-up time 2 rho R^2 / (9 mu), rho = rho_p + rho_f / 2."""
    rho = _a(rho_p) + 0.5 * rho_f
    return 2.0 * rho * _a(R) ** 2 / (9.0 * mu)


def terminal_velocity(F_const, R, mu):
    """Velocity at which Stokes drag (Eq 5) balances a constant force: F / (6 pi mu R)."""
    return _vec(F_const) / (6.0 * math.pi * mu * _a(R))[..., None]


def _one_minus_exp_over_s(s):
    """(1 - exp(-s)) / s, accurate for all s >= 0."""
    s = _a(s)
    out = np.empty_like(s)
    small = s < 1e-5
    ss = s[small]
    out[small] = 1.0 - ss / 2.0 + ss * ss / 6.0 - ss**3 / 24.0
    sl = s[~small]
    out[~small] = -np.expm1(-sl) / sl
    return out


def _s_minus_one_minus_exp(s):
    """s - (1 - exp(-s)) = s + expm1(-s), accurate (series) for small s."""
    s = _a(s)
    out = np.empty_like(s)
    small = s < 1e-2
    ss = s[small]
    # s^2/2 - s^3/6 + s^4/24 - ... (9 terms: error < s^11/11! < 1e-29 relative at s = 1e-2)
    term = ss * ss / 2.0
    acc = np.zeros_like(ss)
    for k in range(3, 12):
        acc = acc + term
        term = -term * ss / k
    out[small] = acc
    sl = s[~small]
    out[~small] = sl + np.expm1(-sl)
    return out


def free_particle_velocity(t, v_term, tau, v0=0.0):
    """Velocity of a free particle obeying m_eff dv/dt = 6 pi mu R (v_term - v) (Eq 22).

    v(t) = v_term + (v0 - v_term) exp(-t / tau). With v0 = 0 this is the derivative of Eq 24.
    `v_term` and `v0` may be vectors (..., 3); t and tau broadcast against their leading axes.
    """
    t = _a(t)
    v_term = _a(v_term)
    v0 = _a(v0)
    e = np.exp(-t / _a(tau))
    if v_term.ndim and v_term.shape[-1:] == (3,):
        e = e[..., None]
    return v_term + (v0 - v_term) * e


def free_particle_position(t, x0, v_term, tau, v0=0.0):
    """Position of the free particle of `free_particle_velocity` (Eq 24, general form).

    x(t) = x0 + v_term t + (v0 - v_term) tau (1 - exp(-t/tau)).
    For v0 = 0: x = x0 + v_term [t - tau (1 - exp(-t/tau))], which is the paper's Eq 24
    x = x0 + v_inf tau0 (1 - e^{-t/tau0}) - v_inf t with v_term = -v_inf (the paper takes
    zeta < 0, E_x > 0, so the particle moves towards -x with speed v_inf = eps0 eps_r |zeta| E/mu).
    Evaluated without cancellation for t << tau.
    """
    t = _a(t)
    tau = _a(tau)
    s = t / tau
    v_term = _a(v_term)
    v0 = _a(v0)
    lag = tau * _s_minus_one_minus_exp(np.broadcast_to(s, np.broadcast(s, tau).shape))
    ramp = t * _one_minus_exp_over_s(np.broadcast_to(s, np.broadcast(s, tau).shape))
    if (v_term.ndim and v_term.shape[-1:] == (3,)) or (v0.ndim and v0.shape[-1:] == (3,)):
        lag = lag[..., None]
        ramp = ramp[..., None]
    # x0 + v_term*(t - tau(1-e)) + v0*tau*(1-e)
    return _a(x0) + v_term * lag + v0 * ramp


def travel_time(x0, v_inf_abs, tau, tol=1e-15, maxiter=200):
    """Eq 26: time for a particle starting at rest at distance x0 > 0 to reach x = 0.

    Solves t + tau exp(-t/tau) - tau - x0 / v_inf = 0 by Newton's method (vectorised).
    """
    x0 = _a(x0)
    tau = _a(tau)
    d = x0 / _a(v_inf_abs)
    t = d + tau  # upper bound (the lag never exceeds tau)
    for _ in range(maxiter):
        g = tau * _s_minus_one_minus_exp(t / tau) - d
        dg = -np.expm1(-t / tau)
        step = g / dg
        t = t - step
        if np.all(np.abs(step) <= tol * np.abs(t)):
            break
    return t


# --------------------------------------------------------------------------------------------
# pair forces
# --------------------------------------------------------------------------------------------

def pair_geometry(xi, xj, Ri, Rj):
    """(h, r, n, dx): gap, centre distance, unit vector from j to i, x_i - x_j."""
    dx = _vec(xi) - _vec(xj)
    r = np.sqrt(_dot(dx, dx))
    h = r - _a(Ri) - _a(Rj)
    n = dx / r[..., None]
    return h, r, n, dx


def reduced_radius(Ri, Rj):
    """Eq 18: Rr = 2 Ri Rj / (Ri + Rj)."""
    Ri = _a(Ri)
    Rj = _a(Rj)
    return 2.0 * Ri * Rj / (Ri + Rj)


def lubrication_beta(h, Ri, Rj, mu, hmin=HMIN_DEFAULT):
    """Squeeze resistance of Eq 17: 3 pi mu Rr^2 / (2 max(h, hmin))."""
    g = np.maximum(_a(h), hmin)
    Rr = reduced_radius(Ri, Rj)
    return 3.0 * math.pi * mu * Rr * Rr / (2.0 * g)


def lubrication_pair_force(xi, xj, vi, vj, Ri, Rj, mu, cutoff=CUTOFF_DEFAULT,
                           hmin=HMIN_DEFAULT):
    """Eq 17: force on i, F_i = -beta ((v_i - v_j).n) n, zero for h > cutoff max(Ri, Rj)."""
    h, r, n, dx = pair_geometry(xi, xj, Ri, Rj)
    beta = lubrication_beta(h, Ri, Rj, mu, hmin)
    vn = _dot(_vec(vi) - _vec(vj), n)
    act = h <= cutoff * np.maximum(_a(Ri), _a(Rj))
    return np.where(act[..., None], -(beta * vn)[..., None] * n, 0.0)


def vdw_force_magnitude(h, Ri, Rj, A, hmin=HMIN_DEFAULT):
    """Eq 16 magnitude with g = max(h, hmin) (no cut-off):

    32 A Ri^3 Rj^3 (g + Ri + Rj) / (3 g^2 (g + 2Ri + 2Rj)^2 (g^2 + 2gRi + 2gRj + 4RiRj)^2).
    """
    g = np.maximum(_a(h), hmin)
    Ri = _a(Ri)
    Rj = _a(Rj)
    A = _a(A)
    q = g * g + 2.0 * g * Ri + 2.0 * g * Rj + 4.0 * Ri * Rj
    s = g + 2.0 * Ri + 2.0 * Rj
    return 32.0 * A * Ri**3 * Rj**3 * (g + Ri + Rj) / (3.0 * g * g * s * s * q * q)


def vdw_pair_force(xi, xj, Ri, Rj, A, cutoff=CUTOFF_DEFAULT, hmin=HMIN_DEFAULT):
    """Eq 16 as a vector: force on i, attractive (towards j), zero beyond the Eq 20 cut-off."""
    h, r, n, dx = pair_geometry(xi, xj, Ri, Rj)
    F = vdw_force_magnitude(h, Ri, Rj, A, hmin)
    act = h <= cutoff * np.maximum(_a(Ri), _a(Rj))
    return np.where(act[..., None], -F[..., None] * n, 0.0)


def _hamaker_terms(h, Ri, Rj):
    """(a, b, L): U = -(A/6)(a + b + L), a = 2RiRj/P, b = 2RiRj/Q, L = ln(P/Q) = log1p(-2b).

    P = h (h + 2Ri + 2Rj) = r^2 - (Ri+Rj)^2, Q = (h + 2Ri)(h + 2Rj) = r^2 - (Ri-Rj)^2, Q - P = 4RiRj.
    """
    h = _a(h)
    Ri = _a(Ri)
    Rj = _a(Rj)
    P = h * (h + 2.0 * Ri + 2.0 * Rj)
    Q = (h + 2.0 * Ri) * (h + 2.0 * Rj)
    a = 2.0 * Ri * Rj / P
    b = 2.0 * Ri * Rj / Q
    return a, b, np.log1p(-2.0 * b)


def hamaker_energy(h, Ri, Rj, A):
    """Hamaker sphere-sphere energy (J), h > 0, no floor, no cut-off:

    U(h) = -(A/6) [2RiRj/(h(h+2Ri+2Rj)) + 2RiRj/((h+2Ri)(h+2Rj))
                   + ln(h(h+2Ri+2Rj)/((h+2Ri)(h+2Rj)))],  dU/dh = Eq 16 > 0.

    The bracket cancels to O(b^3) for large gaps (b = 2RiRj/Q small); it is summed from its
    series sum_{m>=3} 2^(m-1) (m-2)/m b^m there, so the result is accurate to a few ulp
    everywhere (the direct formula loses about log10(1.5/b^2) digits).
    """
    a, b, L = _hamaker_terms(h, Ri, Rj)
    direct = a + b + L
    b_arr = np.asarray(b)
    series = np.zeros_like(b_arr)
    bm = b_arr**3
    for m in range(3, 90):  # 2b < 0.4 where used: 0.4^87 < 1e-34
        series = series + 2.0 ** (m - 1) * (m - 2) / m * bm
        bm = bm * b_arr
    bracket = np.where(b_arr < 0.2, series, direct)
    return -_a(A) / 6.0 * bracket


def hamaker_energy_condition(h, Ri, Rj):
    """Condition number (|a| + |b| + |L|) / |a + b + L| of the spec's direct energy formula.

    An implementation that evaluates the spec's formula term by term in double precision has a
    relative error of about 1e-16 times this number.
    """
    a, b, L = _hamaker_terms(h, Ri, Rj)
    bracket = -6.0 * hamaker_energy(h, Ri, Rj, 1.0)
    return (np.abs(a) + np.abs(b) + np.abs(L)) / np.abs(bracket)


def vdw_energy_continued(h, Ri, Rj, A, hmin=HMIN_DEFAULT):
    """The spec's energy for any gap: U(h) for h >= hmin, U(hmin) + F(hmin) (h - hmin) below."""
    h = _a(h)
    U = hamaker_energy(np.maximum(h, hmin), Ri, Rj, A)
    Ulin = hamaker_energy(hmin, Ri, Rj, A) + vdw_force_magnitude(hmin, Ri, Rj, A, hmin) * (h - hmin)
    return np.where(h < hmin, Ulin, U)


def vdw_pair_energy(h, Ri, Rj, A, cutoff=CUTOFF_DEFAULT, hmin=HMIN_DEFAULT, shift=False):
    """Energy epd/vdw tallies for a pair: zero beyond h > cutoff max(Ri,Rj); with shift=True
    (pair_modify shift yes) minus U(cutoff max(Ri, Rj))."""
    h = _a(h)
    hcut = cutoff * np.maximum(_a(Ri), _a(Rj))
    U = vdw_energy_continued(h, Ri, Rj, A, hmin)
    if shift:
        U = U - vdw_energy_continued(hcut, Ri, Rj, A, hmin)
    return np.where(h <= hcut, U, 0.0)


# --------------------------------------------------------------------------------------------
# double layer (Eqs 11-12): Yukawa potential between two spheres
# --------------------------------------------------------------------------------------------
#
# Eq 11 is the screened potential of one sphere, V(r) = q/(4 pi eps0 eps_r) e^{kR}/(1+kR)
# e^{-kr}/r. Between spheres i and j the energy is q_j V_i(r) with the screening factor of both
# spheres (DLVO superposition): U = q_i q_j/(4 pi eps0 eps_r) e^{kRi}/(1+kRi) e^{kRj}/(1+kRj)
# e^{-kr}/r, q from Eq 6. The exponentials are combined in log space here (e^{kR} alone overflows
# for kR > 709): log U = log(q_i q_j/(4 pi eps0 eps_r)) + kRi - log1p(kRi) + kRj - log1p(kRj)
# - kr - log r. The gap floor applies to r: r = Ri + Rj + max(h, hmin).


def _yukawa_r(h, Ri, Rj, hmin):
    return _a(Ri) + _a(Rj) + np.maximum(_a(h), hmin)


def yukawa_log_energy(h, Ri, Rj, zeta, eps_r, kappa, hmin=HMIN_DEFAULT):
    """log U (J) of the double-layer energy at gap max(h, hmin), for zeta != 0."""
    Ri = _a(Ri)
    Rj = _a(Rj)
    r = _yukawa_r(h, Ri, Rj, hmin)
    qq = q_eff(Ri, zeta, eps_r, kappa) * q_eff(Rj, zeta, eps_r, kappa)
    kRi, kRj = kappa * Ri, kappa * Rj
    return (np.log(qq / (4.0 * math.pi * EPS0 * eps_r)) + kRi - np.log1p(kRi) + kRj
            - np.log1p(kRj) - kappa * r - np.log(r))


def yukawa_log_force(h, Ri, Rj, zeta, eps_r, kappa, hmin=HMIN_DEFAULT):
    """log F of the repulsion F = -dU/dr = U (1 + k r)/r at gap max(h, hmin)."""
    r = _yukawa_r(h, Ri, Rj, hmin)
    return (yukawa_log_energy(h, Ri, Rj, zeta, eps_r, kappa, hmin) + np.log1p(kappa * r)
            - np.log(r))


def yukawa_force_magnitude(h, Ri, Rj, zeta, eps_r, kappa, hmin=HMIN_DEFAULT):
    """Repulsion (N) at gap max(h, hmin), no cut-off."""
    return np.exp(yukawa_log_force(h, Ri, Rj, zeta, eps_r, kappa, hmin))


def yukawa_eq12_force(r, R, zeta, eps_r, kappa):
    """Eq 12 as printed (equal radii, kappa R >> 1), evaluated naively: overflows for kR > 354."""
    q = q_eff(R, zeta, eps_r, kappa)
    with np.errstate(over="ignore", invalid="ignore"):
        return (q * q / (4.0 * math.pi * EPS0 * eps_r) * (np.exp(kappa * R) / (kappa * R)) ** 2
                * (1.0 + kappa * r) * np.exp(-kappa * r) / r**2)


def yukawa_pair_force(xi, xj, Ri, Rj, zeta, eps_r, kappa, cutoff=CUTOFF_DEFAULT,
                      hmin=HMIN_DEFAULT):
    """Force on i, repulsive (away from j), zero beyond the Eq 20 cut-off."""
    h, r, n, dx = pair_geometry(xi, xj, Ri, Rj)
    F = yukawa_force_magnitude(h, Ri, Rj, zeta, eps_r, kappa, hmin)
    act = h <= cutoff * np.maximum(_a(Ri), _a(Rj))
    return np.where(act[..., None], F[..., None] * n, 0.0)


def yukawa_pair_energy(h, Ri, Rj, zeta, eps_r, kappa, cutoff=CUTOFF_DEFAULT, hmin=HMIN_DEFAULT,
                       shift=False):
    """Energy epd/yukawa tallies: U(h) for h >= hmin, U(hmin) + F(hmin) (hmin - h) below; zero
    beyond the cut-off; with shift=True minus U(cutoff max(Ri, Rj))."""
    h = _a(h)
    U = np.exp(yukawa_log_energy(h, Ri, Rj, zeta, eps_r, kappa, hmin))
    F = yukawa_force_magnitude(h, Ri, Rj, zeta, eps_r, kappa, hmin)
    U = np.where(h < hmin, U + F * (hmin - h), U)
    hcut = cutoff * np.maximum(_a(Ri), _a(Rj))
    if shift:
        U = U - np.exp(yukawa_log_energy(hcut, Ri, Rj, zeta, eps_r, kappa, hmin))
    return np.where(h <= hcut, U, 0.0)


# --------------------------------------------------------------------------------------------
# walls and fix epd/field
# --------------------------------------------------------------------------------------------

WALL_NORMALS = {
    "xlo": (0, +1.0), "xhi": (0, -1.0),
    "ylo": (1, +1.0), "yhi": (1, -1.0),
    "zlo": (2, +1.0), "zhi": (2, -1.0),
}


@dataclass(frozen=True)
class Wall:
    """A flat wall of fix epd/field: face in xlo..zhi and the plane's coordinate."""
    face: str
    coord: float

    @property
    def axis(self) -> int:
        return WALL_NORMALS[self.face][0]

    @property
    def sign(self) -> float:
        return WALL_NORMALS[self.face][1]

    @property
    def normal(self) -> np.ndarray:
        n = np.zeros(3)
        n[self.axis] = self.sign
        return n


def _walls(walls) -> list[Wall]:
    return [w if isinstance(w, Wall) else Wall(*w) for w in walls]


def wall_gap(x, R, wall) -> np.ndarray:
    """Signed distance of the centre from the wall plane into the box, minus R."""
    w = wall if isinstance(wall, Wall) else Wall(*wall)
    x = _vec(x)
    d = (x[..., w.axis] - w.coord) if w.sign > 0 else (w.coord - x[..., w.axis])
    return d - _a(R)


def wall_lubrication_force(x, v, R, mu, walls, cutoff=CUTOFF_DEFAULT, hmin=HMIN_DEFAULT):
    """Eq 19 summed over the walls: -(6 pi mu R^2 / max(h, hmin)) (v.n) n for h <= cutoff R.

    Returns (F (..., 3), inside (...,) bool: inside the cut-off of at least one wall).
    """
    x = _vec(x)
    v = _vec(v)
    R = _a(R)
    F = np.zeros(np.broadcast(x, v).shape)
    inside = np.zeros(F.shape[:-1], dtype=bool)
    for w in _walls(walls):
        h = wall_gap(x, R, w)
        act = h <= cutoff * R
        g = np.maximum(h, hmin)
        # v.n = sign * v[axis]; F = -c (v.n) n has only the axis component -c * v[axis]
        c = 6.0 * math.pi * mu * R * R / g
        F[..., w.axis] += np.where(act, -c * v[..., w.axis], 0.0)
        inside |= act
    return F, inside


@dataclass
class FieldFixResult:
    """What fix epd/field produces for its group."""
    force: np.ndarray  # final per-atom force (incl. `other_forces`), after the rescaling
    field: np.ndarray  # per-atom parts, before rescaling
    drag: np.ndarray
    gb: np.ndarray
    wall: np.ndarray
    inside: np.ndarray  # bool per atom: within some wall's cut-off
    vector: np.ndarray  # the 13-element global vector (sums over the group)


def field_fix_forces(x, v, R, m_p, *, efield, zeta, viscosity, permittivity, kappa=None,
                     gravity=(0.0, 0.0, 0.0), fluid_density=0.0, walls=(), wall_cutoff=1.0,
                     wall_hmin=HMIN_DEFAULT, other_forces=None) -> FieldFixResult:
    """Per-atom result of fix epd/field on atoms with positions x, velocities v, radii R and
    masses m_p (rmass).

    f = (other_forces + F_field + F_drag + F_gb + F_wall) * m_p/(m_p + m_a) if fluid_density > 0,
    without the factor otherwise. `other_forces` are the forces already on the atoms when the
    fix acts (pair forces, other fixes). The global vector sums the four parts before the
    rescaling: [field xyz, drag xyz, gravity+buoyancy xyz, wall xyz, count inside a cut-off].
    """
    x = _vec(x)
    v = _vec(v)
    R = _a(R)
    m_p = _a(m_p)
    ff = field_force(R, efield, zeta, permittivity, kappa)
    fd = stokes_drag(R, v, viscosity)
    fg = gravity_buoyancy(m_p, R, gravity, fluid_density)
    fw, inside = wall_lubrication_force(x, v, R, viscosity, walls, wall_cutoff, wall_hmin)
    total = ff + fd + fg + fw
    if other_forces is not None:
        total = total + _vec(other_forces)
    if fluid_density > 0.0:
        total = total * added_mass_factor(m_p, R, fluid_density)[..., None]
    vector = np.concatenate([ff.sum(axis=0), fd.sum(axis=0), fg.sum(axis=0), fw.sum(axis=0),
                             [float(np.count_nonzero(inside))]])
    return FieldFixResult(total, ff, fd, fg, fw, inside, vector)


# --------------------------------------------------------------------------------------------
# brute-force pair sums for whole configurations
# --------------------------------------------------------------------------------------------

@dataclass
class PairResult:
    force: np.ndarray  # (N, 3) total pair force per atom
    abs_sum: np.ndarray  # (N,) sum over partners of |F_ij| (a rounding scale per atom)
    eatom: np.ndarray  # (N,) half of each pair energy to each partner
    energy: float  # total pair energy (evdwl)
    npairs_lub: int
    npairs_vdw: int


def pair_forces(x, v, R, types=None, *, box=None, periodic=(False, False, False),
                lubricate: dict | None = None, vdw: dict | None = None,
                yukawa: dict | None = None) -> PairResult:
    """All-pairs sum of epd/lubricate, epd/vdw and epd/yukawa forces (O(N^2), minimum image).

    yukawa: dict(zeta=..., eps_r=..., kappa=..., cutoff=1.0, hmin=4e-10, shift=False)

    lubricate: dict(mu=..., cutoff=1.0, hmin=4e-10)
    vdw: dict(A=<scalar or (ntypes+1, ntypes+1) matrix indexed by type>, cutoff=1.0,
              hmin=4e-10, shift=False)
    box: ((xlo, xhi), (ylo, yhi), (zlo, zhi)); periodic: flags per dimension. The minimum
    image is only correct if every period exceeds twice the largest interaction distance.
    """
    x = _vec(x)
    n = x.shape[0]
    v = np.zeros_like(x) if v is None else _vec(v)
    R = _a(R)
    types = np.ones(n, dtype=int) if types is None else np.asarray(types, dtype=int)
    i, j = np.triu_indices(n, k=1)
    dx = x[i] - x[j]
    if box is not None:
        for d in range(3):
            if periodic[d]:
                L = box[d][1] - box[d][0]
                dx[:, d] -= L * np.round(dx[:, d] / L)
    xj_img = x[i] - dx  # image of j nearest to i
    force = np.zeros_like(x)
    abs_sum = np.zeros(n)
    eatom = np.zeros(n)
    energy = 0.0
    h, _, _, _ = pair_geometry(x[i], xj_img, R[i], R[j])

    def add(F, U=None):
        """Adds the pair forces F (on i; -F on j) and energies U; returns the pairs acting."""
        nonlocal energy
        np.add.at(force, i, F)
        np.add.at(force, j, -F)
        mag = np.sqrt(_dot(F, F))
        np.add.at(abs_sum, i, mag)
        np.add.at(abs_sum, j, mag)
        if U is not None:
            np.add.at(eatom, i, 0.5 * U)
            np.add.at(eatom, j, 0.5 * U)
            energy += float(U.sum())
        return int(np.count_nonzero(mag))

    nl = nv = 0
    if lubricate is not None:
        nl = add(lubrication_pair_force(x[i], xj_img, v[i], v[j], R[i], R[j], lubricate["mu"],
                                        lubricate.get("cutoff", CUTOFF_DEFAULT),
                                        lubricate.get("hmin", HMIN_DEFAULT)))
    if vdw is not None:
        A = vdw["A"]
        Aij = _a(A)[types[i], types[j]] if np.ndim(A) == 2 else np.full(i.shape, float(A))
        c = vdw.get("cutoff", CUTOFF_DEFAULT)
        hm = vdw.get("hmin", HMIN_DEFAULT)
        nv = add(vdw_pair_force(x[i], xj_img, R[i], R[j], Aij, c, hm),
                 vdw_pair_energy(h, R[i], R[j], Aij, c, hm, vdw.get("shift", False)))
    if yukawa is not None:
        y = dict(yukawa)
        c = y.pop("cutoff", CUTOFF_DEFAULT)
        hm = y.pop("hmin", HMIN_DEFAULT)
        shift = y.pop("shift", False)
        add(yukawa_pair_force(x[i], xj_img, R[i], R[j], cutoff=c, hmin=hm, **y),
            yukawa_pair_energy(h, R[i], R[j], cutoff=c, hmin=hm, shift=shift, **y))
    return PairResult(force, abs_sum, eatom, energy, nl, nv)


# --------------------------------------------------------------------------------------------
# geometry helpers: isolated cases with bit-exact gaps
# --------------------------------------------------------------------------------------------
#
# If every coordinate and radius is an integer multiple of a power of two q and every sum or
# difference stays below 2^53 q, then x_i - x_j and r - Ri - Rj are exact in any order of
# operations. Two set-ups make r = sqrt(dx^2 + dy^2 + dz^2) exact too:
#   * axis-aligned offsets (sqrt(fl(d*d)) == |d| in binary floating point), any q;
#   * offsets m q (a, b, c) with an integer Pythagorean quadruple a^2 + b^2 + c^2 = D^2 and
#     (D m)^2 < 2^53: every square, partial sum and the root are then exact integers times q^2.
# With QUANTUM = 2^-37 m (7.3e-12 m) the second works for r < 94906265 q = 6.9e-4 m; with
# QUANTUM_FINE = 2^-60 m (8.7e-19 m) the first works for all |coordinates| < 2^-7 m = 7.8 mm.
# A force evaluated at such an exact gap differs between two correct implementations only by
# the rounding of the force formula itself (~1e-15 relative).

QUANTUM = 2.0**-37
QUANTUM_FINE = 2.0**-60
FINE_LIMIT = 2.0**-7  # |coordinates| below this keep multiples of QUANTUM_FINE exact
_MAX_DM = 94906265  # floor(sqrt(2^53))

PYTHAGOREAN_DIRECTIONS = [
    (1, 0, 0, 1), (0, 1, 0, 1), (0, 0, 1, 1),
    (1, 2, 2, 3), (2, 1, 2, 3), (2, 2, 1, 3),
    (2, 3, 6, 7), (3, 6, 2, 7), (6, 2, 3, 7),
    (1, 4, 8, 9), (4, 4, 7, 9), (8, 1, 4, 9), (4, 7, 4, 9),
    (2, 6, 9, 11), (6, 6, 7, 11), (9, 2, 6, 11),
    (3, 4, 12, 13), (12, 3, 4, 13), (4, 12, 3, 13),
    (2, 10, 11, 15), (10, 5, 10, 15), (11, 2, 10, 15),
]


def quantize(x, q=QUANTUM):
    """Round to the nearest multiple of q (a power of two)."""
    return np.round(_a(x) / q) * q


def exact_pair_offset(r_target, direction, rng=None, q=QUANTUM, mode="nearest"):
    """Offset d (x_i = x_j + d) along an integer direction, of exactly computable length.

    direction = (a, b, c, D) with a^2 + b^2 + c^2 = D^2 (one of PYTHAGOREAN_DIRECTIONS);
    random signs if rng is given; |d| = D m q with m rounded from r_target / (D q) by
    mode 'nearest', 'floor' (|d| <= r_target) or 'ceil' (|d| >= r_target).
    Returns (d (3,), r = |d| as a float, exact).
    """
    a, b, c, D = direction
    if a * a + b * b + c * c != D * D:
        raise ValueError(f"{direction} is not a Pythagorean quadruple")
    rnd = {"nearest": np.round, "floor": np.floor, "ceil": np.ceil}[mode]
    m = int(rnd(float(r_target) / (D * q)))
    off_axis = sum(1 for k in (a, b, c) if k != 0) > 1
    if off_axis and D * m > _MAX_DM:
        raise ValueError("offset too long for exact squares with this quantum")
    s = np.ones(3) if rng is None else rng.choice([-1.0, 1.0], size=3)
    d = s * np.array([a, b, c], dtype=float) * float(m) * q
    return d, float(D * m) * q


def grid_centres(n, spacing=1e-3, q=QUANTUM, origin=(0.0, 0.0, 0.0)):
    """n cell centres of a cubic grid, rounded to multiples of q, x fastest; shape (n, 3)."""
    k = max(1, int(math.ceil(n ** (1.0 / 3.0) - 1e-9)))
    while k**3 < n:
        k += 1
    idx = np.array([(ix, iy, iz) for iz in range(k) for iy in range(k) for ix in range(k)][:n],
                   dtype=float)
    return quantize(_a(origin) + idx * spacing, q)
