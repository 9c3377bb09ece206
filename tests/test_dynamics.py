"""Analytic single-particle dynamics with `fix nve/sphere` + `fix epd/field` (SI units).

Every run here integrates the paper's explicit scheme: LAMMPS velocity Verlet with the
EPD forces added in `post_force`.  Time-step choice (derived, not tuned):

* `fix nve/sphere` does v += dt/2 f/m, x += dt v, then computes the forces with that
  *half-step* velocity u, then v += dt/2 f/m.  For a drag-type force f = F - m u/tau the
  half-step velocity obeys u_{n+1} = u_n (1 - dt/tau) + dt F/m, i.e. forward Euler, whose
  decay rate is wrong by a relative ~dt/(2 tau).  The full-step velocity v_n, the positions
  and the 1-1/e crossing time inherit the same relative error ~dt/(2 tau) (checked with a
  numpy emulation of the scheme).  dt = tau0/2000 therefore gives <= 2.5e-4 against the
  1e-3 tolerance.  The fixed point u = F tau/m is exact for any stable dt, so terminal
  velocities agree to ~1e-10.
* Near a surface the resistance is 6 pi mu R (1 + R/(4h)) (pair) or (1 + R/h) (wall), so the
  local relaxation time is tau0/(1 + R/(4h)) or tau0/(1 + R/h): dt = tau0/20000 keeps the
  error of v(h) below ~4e-4 down to h = 0.05 R where the comparison stops.

Sign conventions are derived in each test from the equation of motion.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import epd_reference as ref
from lammps_runner import read_dump, run_lammps, write_sphere_data

# --- paper formulas: the shared numpy reference (tests/epd_reference.py), bound to the
# paper's parameter set -----------------------------------------------------------------------
MU = 1.0e-3              # Pa s (1 cP)
EPS_R = 78.0
ZETA = -1.0e-3           # V
RHO_P = 2500.0           # kg/m^3
RHO_F = 1000.0           # kg/m^3
E_PAPER = 100.0          # V/m

REL_TOL = 1e-3           # analytic-dynamics tolerance (relative)
FORCE_TOL = 1e-10        # force-formula tolerance (relative)


def q_eff(radius, kappa=None):
    """Eq 6 (with kappa) or Eq 7 (without)."""
    return float(ref.q_eff(radius, ZETA, EPS_R, kappa))


def v_inf(efield, radius=None, kappa=None):
    """Eq 3 (kappa None) or Eq 4, as a signed vector along E."""
    return np.asarray(ref.v_inf(np.asarray(efield, dtype=float), ZETA, EPS_R, MU, kappa, radius))


def tau0(radius, rho_p=RHO_P, rho_f=RHO_F):
    """Eq 25 with rho = rho_p + rho_f/2 (added mass m_a = rho_f V / 2)."""
    return float(ref.tau0(radius, rho_p, MU, rho_f))


def volume(radius):
    return float(ref.sphere_volume(radius))


def m_eff(radius, rho_p=RHO_P, rho_f=RHO_F):
    return (rho_p + 0.5 * rho_f) * volume(radius)


# --- deck helpers ---------------------------------------------------------------------------
def fmt(x) -> str:
    return f"{float(x):.17g}"


def vec(v) -> str:
    return " ".join(fmt(c) for c in v)


def field_fix(group, efield=(0.0, 0.0, 0.0), rho_f=RHO_F, extra="") -> str:
    return (f"fix epd {group} epd/field efield {vec(efield)} zeta {fmt(ZETA)} "
            f"viscosity {fmt(MU)} permittivity {fmt(EPS_R)} fluid_density {fmt(rho_f)} {extra}")


def header(boundary="p p p", skin=1e-6) -> str:
    return f"""units si
atom_style sphere
dimension 3
boundary {boundary}
read_data data.txt
neighbor {fmt(skin)} bin
neigh_modify every 1 delay 0 check yes
comm_modify vel yes
"""


def dump_lines(group, every, cols="id x y z vx vy vz fx fy fz") -> str:
    return (f"dump d {group} custom {every} dump.txt {cols}\n"
            f"dump_modify d format float %.17g sort id\n")


def thermo_fix_vector(every) -> str:
    cols = " ".join(f"f_epd[{k}]" for k in range(1, 14))
    return (f"thermo_style custom step {cols}\n"
            f"thermo_modify format float %.17g norm no\n"
            f"thermo {every}\n")


def frames_array(frames, key, atom=0):
    return np.array([fr[key][atom] for fr in frames])


def crossing_time(t, w, level):
    """First time at which the monotone series w(t) reaches `level`, linear interpolation."""
    k = int(np.argmax(w >= level))
    assert k > 0 and w[k] >= level, "curve never reaches the level"
    return t[k - 1] + (level - w[k - 1]) / (w[k] - w[k - 1]) * (t[k] - t[k - 1])


def run_free_particle(workdir: Path, radius, rho_p, rho_f, efield, dt, nsteps, every,
                      extra="", kappa=None):
    workdir.mkdir(parents=True, exist_ok=True)
    write_sphere_data(workdir / "data.txt", ((-1e-3, 1e-3),) * 3, [radius], rho_p,
                      [[0.0, 0.0, 0.0]], v=[[0.0, 0.0, 0.0]])
    kap = f"kappa {fmt(kappa)}" if kappa is not None else ""
    deck = (header(skin=radius) + f"timestep {fmt(dt)}\n"
            "fix nve all nve/sphere\n"
            + field_fix("all", efield, rho_f, f"{kap} {extra}") + "\n"
            + dump_lines("all", every) + thermo_fix_vector(nsteps) + f"run {nsteps}\n")
    res = run_lammps(deck, workdir, timeout=120)
    frames = read_dump(workdir / "dump.txt")
    t = np.array([fr["timestep"] for fr in frames]) * dt
    return res, frames, t


def measured_tau0(t, vx, vinf_x):
    return crossing_time(t, vx / vinf_x, 1.0 - math.exp(-1.0))


# --- Table 2 / formulas ---------------------------------------------------------------------
TABLE2 = [  # (R, printed value, unit scale, decimals printed)
    (1e-6, "0.67", 1e6, 2),    # 0.67 us
    (5e-6, "16.7", 1e6, 1),    # 16.7 us
    (50e-6, "1.67", 1e3, 2),   # 1.67 ms
]


@pytest.mark.no_plugin
@pytest.mark.parametrize("radius,printed,scale,decimals", TABLE2)
def test_table2_tau0_formula(radius, printed, scale, decimals):
    """Eq 25 with rho_p 2500, rho_f 1000, mu 1 cP reproduces Table 2 at its printed precision."""
    assert f"{tau0(radius) * scale:.{decimals}f}" == printed


# --- terminal velocity (Eq 3 / Eq 4 / Eq 13) ------------------------------------------------
TERMINAL_CASES = {
    # name: (efield, kappa*R or None, gravity)
    "eq3_oblique_field": ((100.0, -40.0, 25.0), None, None),
    "eq4_kappaR_10": ((100.0, -40.0, 25.0), 10.0, None),
    "eq13_gravity_buoyancy": ((100.0, 0.0, 0.0), None, (0.0, 0.0, -9.81)),
}


@pytest.mark.parametrize("case", list(TERMINAL_CASES))
def test_terminal_velocity(case, tmp_path):
    """After 25 tau0 the velocity is v_inf (Eq 3; Eq 4 with kappa R = 10; plus the Eq 13
    gravity+buoyancy settling velocity), and the fix vector holds q_eff E, the drag and F_gb."""
    efield, kR, gravity = TERMINAL_CASES[case]
    radius = 5e-6
    tau = tau0(radius)
    dt = tau / 500.0
    nsteps = 25 * 500
    kappa = None if kR is None else kR / radius
    extra = "" if gravity is None else f"gravity {vec(gravity)}"
    res, frames, _ = run_free_particle(tmp_path, radius, RHO_P, RHO_F, efield, dt, nsteps,
                                       nsteps, extra=extra, kappa=kappa)
    expected = v_inf(efield, radius, kappa)
    f_gb = np.zeros(3)
    if gravity is not None:
        f_gb = (RHO_P - RHO_F) * volume(radius) * np.asarray(gravity)
        expected = expected + f_gb / (6.0 * math.pi * MU * radius)
    v_end = np.array([frames[-1][k][0] for k in ("vx", "vy", "vz")])
    scale = np.linalg.norm(expected)
    assert np.max(np.abs(v_end - expected)) <= REL_TOL * scale, (v_end, expected)
    if kR is not None:
        # the Henry factor (6+kR)/(9+kR) = 16/19 must be visible: Eq 3 alone would fail
        eq3 = v_inf(efield)
        assert np.max(np.abs(v_end - eq3)) > 100 * REL_TOL * scale

    th = res.thermo()
    last = {k: th[f"f_epd[{k}]"][-1] for k in range(1, 14)}
    f_field = q_eff(radius, kappa) * np.asarray(efield)
    fmag = np.linalg.norm(f_field)
    for d in range(3):
        assert abs(last[1 + d] - f_field[d]) <= FORCE_TOL * fmag
        assert abs(last[7 + d] - f_gb[d]) <= FORCE_TOL * max(np.linalg.norm(f_gb), fmag)
        # drag balances field + F_gb at the terminal state (drag uses the half-step velocity)
        drag = -6.0 * math.pi * MU * radius * expected[d]
        assert abs(last[4 + d] - drag) <= 1e-6 * np.linalg.norm(f_field + f_gb)
        assert last[10 + d] == 0.0
    assert last[13] == 0.0


# --- speed-up curve (Eq 24 and its derivative) ----------------------------------------------
@pytest.mark.parametrize("radius", [1e-6, 5e-6, 50e-6], ids=["R1um", "R5um", "R50um"])
def test_speedup_curve(radius, tmp_path):
    """v(t) = v_inf (1 - exp(-t/tau0)) and x(t) = x0 + v_inf [t - tau0 (1 - exp(-t/tau0))]
    (Eq 24, signed: zeta < 0, E_x > 0, so the particle moves towards -x) at every dumped
    time from 0.05 tau0 to 20 tau0; tau0 measured from the 1-1/e crossing equals Eq 25."""
    tau = tau0(radius)
    dt = tau / 2000.0
    nsteps = 20 * 2000
    efield = (E_PAPER, 0.0, 0.0)
    _, frames, t = run_free_particle(tmp_path, radius, RHO_P, RHO_F, efield, dt, nsteps, 20)
    vinf = v_inf(efield)[0]
    assert vinf < 0.0
    vx = frames_array(frames, "vx")
    x = frames_array(frames, "x")
    assert x[0] == 0.0 and vx[0] == 0.0

    tau_meas = measured_tau0(t, vx, vinf)
    assert abs(tau_meas / tau - 1.0) <= REL_TOL, (tau_meas, tau)

    sel = t >= 0.05 * tau
    assert sel.sum() > 1000
    v_exact = ref.free_particle_velocity(t[sel], vinf, tau)          # d/dt of Eq 24
    x_exact = ref.free_particle_position(t[sel], 0.0, vinf, tau)     # Eq 24, x0 = 0
    # independent spelling of Eq 24 as printed (v_inf > 0 there, motion towards -x)
    speed = abs(vinf)
    np.testing.assert_allclose(
        x_exact, speed * tau * (1.0 - np.exp(-t[sel] / tau)) - speed * t[sel],
        rtol=1e-9, atol=1e-12 * speed * tau)
    assert np.max(np.abs(vx[sel] / v_exact - 1.0)) <= REL_TOL
    assert np.max(np.abs(x[sel] / x_exact - 1.0)) <= REL_TOL
    assert abs(vx[-1] / vinf - 1.0) <= REL_TOL
    # transverse components stay exactly at rest
    for k in ("y", "z", "vy", "vz"):
        assert np.all(frames_array(frames, k) == 0.0)


# --- added mass -----------------------------------------------------------------------------
def test_added_mass_changes_tau0(tmp_path):
    """fluid_density 0 vs 1000: measured tau0 = 2 (rho_p + rho_f/2) R^2 / (9 mu) in both runs,
    their ratio is (2500 + 500)/2500 = 1.2, and v_inf is unchanged (no gravity)."""
    radius = 5e-6
    efield = (E_PAPER, 0.0, 0.0)
    vinf = v_inf(efield)[0]
    measured = {}
    for rho_f in (0.0, 1000.0):
        tau = tau0(radius, RHO_P, rho_f)
        dt = tau / 2000.0
        _, frames, t = run_free_particle(tmp_path / f"rhof{int(rho_f)}", radius, RHO_P, rho_f,
                                         efield, dt, 20 * 2000, 20)
        vx = frames_array(frames, "vx")
        measured[rho_f] = measured_tau0(t, vx, vinf)
        assert abs(measured[rho_f] / tau - 1.0) <= REL_TOL, (rho_f, measured[rho_f], tau)
        assert abs(vx[-1] / vinf - 1.0) <= REL_TOL
    ratio = measured[1000.0] / measured[0.0]
    assert abs(ratio / 1.2 - 1.0) <= REL_TOL, ratio


# --- pair lubrication: force check (Eq 8 / 17 / 18) -----------------------------------------
N_HAT = np.array([1.0, 2.0, 2.0]) / 3.0   # oblique line of centres (fixed -> mobile)


def two_particle_deck(r_mobile, r_fixed, gap, v_mobile, v_fixed=(0.0, 0.0, 0.0),
                      with_fix=True, pair="pair_style epd/lubricate 1e-3", workdir=None):
    # symmetric about the box centre: every component of the separation changes sign there, so
    # on 2 MPI ranks the two atoms sit in different sub-domains (ghost velocities are needed)
    d = r_mobile + r_fixed + gap
    x_fixed = -0.5 * d * N_HAT
    x_mobile = 0.5 * d * N_HAT
    write_sphere_data(workdir / "data.txt", ((-2e-4, 2e-4),) * 3, [r_fixed, r_mobile], RHO_P,
                      [x_fixed, x_mobile], v=[v_fixed, v_mobile])
    fix = field_fix("mobile", rho_f=0.0) if with_fix else ""
    return (header(skin=1e-6) + "group mobile id 2\n" + pair + "\npair_coeff * *\n"
            "fix nve mobile nve/sphere\n" + fix + "\n"
            + dump_lines("all", 1) + thermo_fix_vector(1) + "run 0\n")


@pytest.mark.parametrize("r_fixed,gap_over_r,nprocs", [
    (5e-6, 0.01, 1), (5e-6, 0.1, 1), (5e-6, 0.5, 1), (5e-6, 0.95, 1),
    (2e-6, 0.1, 1),   # unequal radii: ratio Rr^2/(4 R h) with Rr = 2 Ri Rj/(Ri + Rj) (Eq 18)
    (5e-6, 0.1, 2),   # the two atoms on different MPI ranks
])
def test_head_on_lubrication_over_drag(r_fixed, gap_over_r, nprocs, tmp_path):
    """run 0, mobile particle moving head-on toward a fixed particle at gap h: lubrication
    force / Stokes drag = R/(4h) (Eq 8; Rr^2/(4 R h) for unequal radii), both opposing the
    motion, and the fixed particle feels the opposite force, all within 1e-10."""
    tmp_path.mkdir(exist_ok=True)
    r_mob = 5e-6
    h = gap_over_r * r_mob
    v0 = 1e-3
    v_mob = -v0 * N_HAT                     # approaching: velocity along -n
    deck = two_particle_deck(r_mob, r_fixed, h, v_mob, workdir=tmp_path)
    res = run_lammps(deck, tmp_path, nprocs=nprocs, timeout=60)
    fr = read_dump(tmp_path / "dump.txt")[0]
    th = res.thermo()
    drag = np.array([th[f"f_epd[{k}]"][0] for k in (4, 5, 6)])
    np.testing.assert_allclose(drag, -6.0 * math.pi * MU * r_mob * v_mob, rtol=FORCE_TOL,
                               atol=0)
    f_fixed = np.array([fr[k][0] for k in ("fx", "fy", "fz")])
    f_mobile = np.array([fr[k][1] for k in ("fx", "fy", "fz")])
    lub = f_mobile - drag                   # no field (E = 0), no other force on the mobile one
    rr = 2.0 * r_mob * r_fixed / (r_mob + r_fixed)
    ratio = rr**2 / (4.0 * r_mob * h)       # = R/(4h) for equal radii
    if r_fixed == r_mob:
        assert ratio == pytest.approx(r_mob / (4.0 * h), rel=1e-15)
    scale = np.linalg.norm(lub)
    assert scale > 0.0
    assert np.max(np.abs(lub - ratio * drag)) <= FORCE_TOL * scale, (lub, ratio * drag)
    assert np.max(np.abs(f_fixed + lub)) <= FORCE_TOL * scale
    assert abs(np.linalg.norm(lub) / np.linalg.norm(drag) - ratio) <= FORCE_TOL * ratio


@pytest.mark.parametrize("nprocs", [1, 2])
def test_pair_lubrication_normal_component_only(nprocs, tmp_path):
    """Eq 17: F_i = -(3 pi mu Rr^2 / (2h)) ((v_i - v_j).n) n with both particles moving and a
    tangential relative velocity (which must not contribute); no fix, dumped force = pair.
    On 2 ranks the partner is a ghost atom, so its velocity must be communicated."""
    tmp_path.mkdir(exist_ok=True)
    ri, rj, h = 5e-6, 3e-6, 0.2e-6
    t_hat = np.array([2.0, -1.0, 0.0]) / math.sqrt(5.0)   # perpendicular to N_HAT
    vi = -2e-3 * N_HAT + 5e-3 * t_hat
    vj = 0.5e-3 * N_HAT - 1e-3 * t_hat
    deck = two_particle_deck(ri, rj, h, vi, vj, with_fix=False, workdir=tmp_path)
    deck = deck.replace(thermo_fix_vector(1), "thermo_style custom step\n")
    run_lammps(deck, tmp_path, nprocs=nprocs, timeout=60)
    fr = read_dump(tmp_path / "dump.txt")[0]
    f_j = np.array([fr[k][0] for k in ("fx", "fy", "fz")])
    f_i = np.array([fr[k][1] for k in ("fx", "fy", "fz")])
    rr = 2.0 * ri * rj / (ri + rj)
    beta = 3.0 * math.pi * MU * rr**2 / (2.0 * h)
    expected = -beta * np.dot(vi - vj, N_HAT) * N_HAT
    scale = np.linalg.norm(expected)
    assert np.max(np.abs(f_i - expected)) <= FORCE_TOL * scale, (f_i, expected)
    assert np.max(np.abs(f_j + expected)) <= FORCE_TOL * scale


@pytest.mark.parametrize("gap_over_r,cutoff,acts", [
    (0.99, 1.0, True), (1.01, 1.0, False), (1.5, 2.0, True), (2.1, 2.0, False)])
def test_pair_lubrication_cutoff(gap_over_r, cutoff, acts, tmp_path):
    """Eq 20: the pair lubrication acts iff h <= cutoff * max(Ri, Rj)."""
    tmp_path.mkdir(exist_ok=True)
    r_mob, r_fixed = 3e-6, 5e-6
    h = gap_over_r * max(r_mob, r_fixed)
    deck = two_particle_deck(r_mob, r_fixed, h, -1e-3 * N_HAT, with_fix=False,
                             pair=f"pair_style epd/lubricate 1e-3 cutoff {fmt(cutoff)}",
                             workdir=tmp_path)
    deck = deck.replace(thermo_fix_vector(1), "thermo_style custom step\n")
    run_lammps(deck, tmp_path, timeout=60)
    fr = read_dump(tmp_path / "dump.txt")[0]
    f_fixed = np.array([fr[k][0] for k in ("fx", "fy", "fz")])
    rr = 2.0 * r_mob * r_fixed / (r_mob + r_fixed)
    expected = 3.0 * math.pi * MU * rr**2 / (2.0 * h) * 1e-3
    if acts:
        assert abs(np.linalg.norm(f_fixed) / expected - 1.0) <= FORCE_TOL
    else:
        assert np.all(f_fixed == 0.0)


# --- pair lubrication: dynamics (first integral) --------------------------------------------
def approach_run(workdir: Path, radius, h0, v0, coef, wall_face=None, steps_in_tau=0.6):
    """Mobile particle approaching a fixed particle (wall_face None) or a wall.

    Returns (h, u) per dumped frame: gap and the velocity component along the inward normal n
    (n points from the obstacle to the particle, so approach means u < 0)."""
    workdir.mkdir(parents=True, exist_ok=True)
    tau = m_eff(radius) / (6.0 * math.pi * MU * radius)
    dt = tau / 20000.0
    nsteps = int(round(steps_in_tau * 20000))
    every = 10
    if wall_face is None:
        n = np.array([1.0, 0.0, 0.0])
        write_sphere_data(workdir / "data.txt", ((-2e-4, 2e-4),) * 3, [radius, radius], RHO_P,
                          [[0.0, 0.0, 0.0], (2 * radius + h0) * n], v=[[0, 0, 0], v0 * n])
        deck = (header(skin=1e-6) + "group mobile id 2\n"
                "pair_style epd/lubricate 1e-3\npair_coeff * *\n")
        fix_extra = ""
        boundary_coord = None
    else:
        dim = "xyz".index(wall_face[0])
        side = 1.0 if wall_face.endswith("lo") else -1.0
        n = np.zeros(3)
        n[dim] = side
        box = [(-2e-4, 2e-4)] * 3
        box[dim] = (-1e-5, 2e-4) if side > 0 else (-2e-4, 1e-5)
        boundary = ["p", "p", "p"]
        boundary[dim] = "f"
        write_sphere_data(workdir / "data.txt", tuple(box), [radius], RHO_P,
                          [(radius + h0) * n], v=[v0 * n])
        deck = header(boundary=" ".join(boundary), skin=1e-6) + "group mobile id 1\n"
        fix_extra = f"wall {wall_face} 0.0"
        boundary_coord = 0.0
    deck += (f"timestep {fmt(dt)}\nfix nve mobile nve/sphere\n"
             + field_fix("mobile", rho_f=RHO_F, extra=fix_extra) + "\n"
             + dump_lines("mobile", every, "id x y z vx vy vz") + f"thermo {nsteps}\n"
             + f"run {nsteps}\n")
    run_lammps(deck, workdir, timeout=120)
    frames = read_dump(workdir / "dump.txt")
    pos = np.array([[fr[k][0] for k in "xyz"] for fr in frames])
    vel = np.array([[fr[k][0] for k in ("vx", "vy", "vz")] for fr in frames])
    if wall_face is None:
        h = pos @ n - 2 * radius
    else:
        h = (pos @ n - boundary_coord) - radius
    u = vel @ n
    return h, u


def first_integral(h, h0, u0, radius, coef):
    """m_eff du/dt = -6 pi mu R u (1 + coef R/h), dh/dt = u  =>
    du/dh = -(1/tau)(1 + coef R/h)  =>  u(h) = u0 + [(h0 - h) + coef R ln(h0/h)] / tau,
    tau = m_eff/(6 pi mu R); coef = 1/4 (pair, Eq 8) or 1 (wall, Eq 19)."""
    tau = m_eff(radius) / (6.0 * math.pi * MU * radius)
    return u0 + ((h0 - h) + coef * radius * np.log(h0 / h)) / tau


def check_approach(h, u, h0, u0, radius, coef):
    h_stop_cmp = 0.05 * radius
    sel = (h >= h_stop_cmp) & (h <= h0)
    assert h.min() < h_stop_cmp, "particle did not reach the small gaps"
    assert sel.sum() >= 50
    pred = first_integral(h[sel], h0, u0, radius, coef)
    assert np.all(u[sel] < 0.0)  # still approaching over the compared range
    err = np.max(np.abs(u[sel] / pred - 1.0))
    assert err <= REL_TOL, err
    # the check has power: a coefficient off by 2, or no lubrication, is far outside 1e-3
    for wrong in (2.0 * coef, 0.5 * coef, 0.0):
        bad = first_integral(h[sel], h0, u0, radius, wrong)
        assert np.max(np.abs(u[sel] / bad - 1.0)) > 20 * REL_TOL


def stopping_velocity(h0, h_stop, radius, coef):
    """Initial normal velocity (< 0) that brings the particle to rest at h_stop."""
    tau = m_eff(radius) / (6.0 * math.pi * MU * radius)
    return -((h0 - h_stop) + coef * radius * math.log(h0 / h_stop)) / tau


def test_pair_lubrication_first_integral(tmp_path):
    """Head-on approach (no field, rho_f 1000) toward a fixed equal sphere:
    u(h) = u0 + (6 pi mu R/m_eff)[(h0 - h) + (R/4) ln(h0/h)] at every dumped gap
    0.05 R <= h <= h0 = 0.5 R, within 1e-3 relative."""
    radius = 5e-6
    h0 = 0.5 * radius
    u0 = stopping_velocity(h0, 0.01 * radius, radius, 0.25)
    h, u = approach_run(tmp_path, radius, h0, u0, 0.25, steps_in_tau=0.6)
    assert h[0] == pytest.approx(h0, rel=1e-12) and u[0] == pytest.approx(u0, rel=1e-12)
    check_approach(h, u, h0, u0, radius, 0.25)


# --- wall lubrication (Eq 19 / 21) ----------------------------------------------------------
@pytest.mark.parametrize("face", ["xlo", "zhi"])
def test_wall_lubrication_first_integral(face, tmp_path):
    """Approach to the electrode wall (wall plane at 0, inside the box):
    u(h) = u0 + (6 pi mu R/m_eff)[(h0 - h) + R ln(h0/h)], h0 = 0.9 R <= R (inside the cut-off),
    at every dumped gap down to 0.05 R, within 1e-3; u = v.n, n the inward wall normal."""
    radius = 5e-6
    h0 = 0.9 * radius
    u0 = stopping_velocity(h0, 0.01 * radius, radius, 1.0)
    h, u = approach_run(tmp_path, radius, h0, u0, 1.0, wall_face=face, steps_in_tau=0.3)
    assert h[0] == pytest.approx(h0, rel=1e-12) and u[0] == pytest.approx(u0, rel=1e-12)
    check_approach(h, u, h0, u0, radius, 1.0)


FACES = ["xlo", "xhi", "ylo", "yhi", "zlo", "zhi"]


def wall_force_run(workdir: Path, face, gap, velocity, extra=""):
    workdir.mkdir(parents=True, exist_ok=True)
    radius = 5e-6
    dim = "xyz".index(face[0])
    side = 1.0 if face.endswith("lo") else -1.0
    coord = 2e-5 * side            # the wall plane is not the box face
    n = np.zeros(3)
    n[dim] = side
    box = [(-2e-4, 2e-4)] * 3
    box[dim] = (-1e-5, 2e-4) if side > 0 else (-2e-4, 1e-5)
    box[dim] = (box[dim][0] + coord, box[dim][1] + coord)
    boundary = ["p", "p", "p"]
    boundary[dim] = "f"
    pos = np.zeros(3)
    pos[dim] = coord + side * (radius + gap)
    write_sphere_data(workdir / "data.txt", tuple(box), [radius], RHO_P, [pos], v=[velocity])
    deck = (header(boundary=" ".join(boundary), skin=1e-6) + "timestep 1e-9\n"
            "fix nve all nve/sphere\n"
            + field_fix("all", rho_f=0.0, extra=f"wall {face} {fmt(coord)} {extra}") + "\n"
            + dump_lines("all", 1) + thermo_fix_vector(1) + "run 0\n")
    res = run_lammps(deck, workdir, timeout=60)
    th = res.thermo()
    fv = np.array([th[f"f_epd[{k}]"][0] for k in range(1, 14)])
    fr = read_dump(workdir / "dump.txt")[0]
    f = np.array([fr[k][0] for k in ("fx", "fy", "fz")])
    return radius, n, fv, f


@pytest.mark.parametrize("face", FACES)
def test_wall_lubrication_force(face, tmp_path):
    """run 0: f_epd[10..12] = -(6 pi mu R^2/h)(v.n) n (Eq 19) for each face with an oblique
    velocity (the tangential part must not contribute), f_epd[13] = 1, and the dumped force is
    drag + wall force; all within 1e-10."""
    velocity = np.array([3e-3, -2e-3, 1e-3])
    gap = 0.3 * 5e-6
    radius, n, fv, f = wall_force_run(tmp_path, face, gap, velocity)
    expected = -(6.0 * math.pi * MU * radius**2 / gap) * np.dot(velocity, n) * n
    scale = np.linalg.norm(expected)
    assert scale > 0.0
    assert np.max(np.abs(fv[9:12] - expected)) <= FORCE_TOL * scale, (fv[9:12], expected)
    assert fv[12] == 1.0
    drag = -6.0 * math.pi * MU * radius * velocity
    np.testing.assert_allclose(fv[3:6], drag, rtol=FORCE_TOL, atol=0)
    assert np.max(np.abs(f - (drag + expected))) <= FORCE_TOL * scale
    # ratio wall lubrication / drag along n is R/h (Eq 19 vs Eq 5)
    assert abs(np.dot(fv[9:12], n) / np.dot(drag, n) - radius / gap) <= FORCE_TOL * radius / gap


@pytest.mark.parametrize("gap_over_r,extra,acts", [
    (0.99, "", True), (1.01, "", False), (1.5, "wall_cutoff 2.0", True),
    (2.1, "wall_cutoff 2.0", False)])
def test_wall_lubrication_cutoff(gap_over_r, extra, acts, tmp_path):
    """Eq 21: the wall force acts iff h <= wall_cutoff * R (default 1); f_epd[13] counts it."""
    velocity = np.array([-1e-3, 0.0, 0.0])
    radius, n, fv, _ = wall_force_run(tmp_path, "xlo", gap_over_r * 5e-6, velocity, extra)
    if acts:
        expected = 6.0 * math.pi * MU * radius / gap_over_r * 1e-3
        assert abs(fv[9] / expected - 1.0) <= FORCE_TOL
        assert fv[12] == 1.0
    else:
        assert np.all(fv[9:12] == 0.0) and fv[12] == 0.0
