"""fix epd/integrate: the stiff-stable integrator of the EPD model (SI units).

The fix replaces `fix nve/sphere`: per particle (m_p + m_a) dv/dt = G - A v with the Stokes
drag, the electrode lubrication (Eq 19) and the pair lubrication (Eq 17) in the resistance A,
solved exactly over each step (exponential update, lubrication coupling by PCG), all other
forces explicit in G. Every expectation here comes from the paper's equations (numbers from
tests/epd_reference.py) or from the interface spec, never from the C++ sources:

* free particle, any step from 0.01 tau0 to 1e6 tau0: Eq 24 at every step to 1e-9;
* added mass in the inertia only: tau0 of Eq 25 and the settling velocity of Eq 13;
* `adapt`: the thermo `time` is the sum of the steps; the overdamped approach to the electrode
  (drag + Eq 19, inertia negligible) takes t = [(h0 - h) + R ln(h0/h)] / v_inf, reached to
  1e-3 within 1000 steps and converging at second order in xfrac; vdW capture does not stall;
* `deposit freeze|contact`, the per-atom / scalar outputs and the deposition log;
* Brownian motion (`temperature T seed S`): D = kT/(6 pi mu R), <v^2> of the scheme, counter-based
  noise independent of the rank count;
* newton on/off, 1 vs 2 ranks, restarts and a second `run` command reproduce per-atom results
  and the adaptive step sequence;
* bad input: a LAMMPS error naming epd/integrate and the keyword.
"""

from __future__ import annotations

import math
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

import epd_reference as ref
from lammps.formats import LogFile
from lammps_runner import read_dump, run_lammps, write_sphere_data

# --- the paper's parameter set --------------------------------------------------------------
MU = 1.0e-3             # Pa s
EPS_R = 78.0
ZETA = -1.0e-3          # V
RHO_P = 2500.0          # kg/m^3
RHO_F = 1000.0          # kg/m^3
E_PAPER = 100.0         # V/m
A_H = 5.0e-20           # J (Hamaker constant of the paper's example)
KB = 1.380649e-23       # J/K (LAMMPS force->boltz in units si)
HMIN_DEFAULT = ref.HMIN_DEFAULT

EQ24_TOL = 1e-9         # the tolerance for Eq 24 (velocity / v_inf, relative position)
AGREE_TOL = 1e-10       # newton on/off, 1 vs 2 ranks
RESTART_TOL = 1e-12     # restart vs unbroken run
TIMEOUT = 120.0


# --- small helpers --------------------------------------------------------------------------
def fmt(x) -> str:
    return f"{float(x):.17g}"


def vec(v) -> str:
    return " ".join(fmt(c) for c in v)


def volume(R):
    return float(ref.sphere_volume(R))


def m_eff(R, rho_p=RHO_P, rho_f=RHO_F):
    return (rho_p + 0.5 * rho_f) * volume(R)


def tau0(R, rho_p=RHO_P, rho_f=RHO_F, mu=MU):
    """Eq 25."""
    return float(ref.tau0(R, rho_p, mu, rho_f))


def v_inf_vec(efield, zeta=ZETA, mu=MU):
    """Eq 3, signed: v = eps0 eps_r zeta E / mu."""
    return np.asarray(ref.v_inf(np.asarray(efield, dtype=float), zeta, EPS_R, mu), dtype=float)


def header(boundary="f f f", skin=1e-6, newton="on", extra="", neigh="bin") -> str:
    return f"""units si
atom_style sphere
atom_modify map array
dimension 3
boundary {boundary}
newton {newton}
{extra}
read_data data.txt
neighbor {fmt(skin)} {neigh}
neigh_modify every 1 delay 0 check yes
comm_modify vel yes
"""


def pair_lines(lub=True, vdw=True, A=A_H, mu=MU, granular=None) -> str:
    styles, coeffs = [], []
    if granular is not None:
        styles.append("granular")
        coeffs.append(f"pair_coeff * * granular {granular}")
    if lub:
        styles.append(f"epd/lubricate {fmt(mu)}")
        coeffs.append("pair_coeff * * epd/lubricate")
    if vdw:
        styles.append("epd/vdw")
        coeffs.append(f"pair_coeff * * epd/vdw {fmt(A)}")
    if not styles:
        return ""
    return f"pair_style hybrid/overlay {' '.join(styles)}\n" + "\n".join(coeffs) + "\n"


def field_line(group="all", efield=(E_PAPER, 0.0, 0.0), zeta=ZETA, mu=MU, rho_f=RHO_F,
               extra="") -> str:
    return (f"fix epd {group} epd/field efield {vec(efield)} zeta {fmt(zeta)} "
            f"viscosity {fmt(mu)} permittivity {fmt(EPS_R)} fluid_density {fmt(rho_f)} {extra}\n")


def dump_lines(every, cols="id x y z vx vy vz f_int", group="all", name="dump.txt") -> str:
    return (f"dump d {group} custom {every} {name} {cols}\n"
            f"dump_modify d format float %.17g sort id\n")


def thermo_lines(every, cols="step time dt f_int f_int[1] f_int[2] f_int[3] f_int[4]",
                 extra="") -> str:
    return (f"thermo_style custom {cols}\n"
            f"thermo_modify format float %.17g {extra}\n"
            f"thermo {every}\n")


def positions(frame):
    return np.stack([frame["x"], frame["y"], frame["z"]], axis=1)


def velocities(frame):
    return np.stack([frame["vx"], frame["vy"], frame["vz"]], axis=1)


def read_dump_data_positions(path: Path):
    """Positions of a write_sphere_data file as a frame-like dict (x, y, z columns)."""
    lines = Path(path).read_text().splitlines()
    k = lines.index("Atoms # sphere") + 2
    rows = []
    while k < len(lines) and lines[k].strip():
        rows.append([float(c) for c in lines[k].split()[4:7]])
        k += 1
    P = np.array(rows)
    return {"x": P[:, 0], "y": P[:, 1], "z": P[:, 2]}


def read_deposition_log(path: Path):
    """(header, rows): rows are (time, id, radius, x, y, z, touched) with ints for id, touched."""
    lines = Path(path).read_text().splitlines()
    header_lines = [ln for ln in lines if ln.startswith("#")]
    rows = []
    for ln in lines:
        if ln.startswith("#") or not ln.strip():
            continue
        f = ln.split()
        assert len(f) == 7, f"deposition log line without 7 columns: {ln!r}"
        rows.append((float(f[0]), int(f[1]), float(f[2]), float(f[3]), float(f[4]),
                     float(f[5]), int(f[6])))
    return header_lines, rows


def run(deck, workdir: Path, nprocs=1, check=True, log=None):
    """run_lammps; with log="name" the deck and log go to in.name / log.name instead (so a
    second run in the same directory does not overwrite them)."""
    if log is None:
        return run_lammps(deck, workdir, nprocs=nprocs, timeout=TIMEOUT, check=check)
    res = run_lammps(deck, workdir, nprocs=nprocs, timeout=TIMEOUT, check=check,
                     args=("-log", log))
    res.log = workdir / log
    return res


# ============================================================================================
# 1. free particle: Eq 24 for any step
# ============================================================================================
FREE_R = 1.0e-6
FREE_E = (E_PAPER, -40.0, 25.0)  # oblique: all three components are checked


def free_particle_run(workdir: Path, dt, nsteps, dump_every=1, R=FREE_R, efield=FREE_E,
                      rho_p=RHO_P, rho_f=RHO_F, extra_field="", fix_extra=""):
    workdir.mkdir(parents=True, exist_ok=True)
    write_sphere_data(workdir / "data.txt", ((-1e-3, 1e-3),) * 3, [R], rho_p, [[0.0, 0.0, 0.0]],
                      v=[[0.0, 0.0, 0.0]])
    deck = (header(skin=R) + f"timestep {fmt(dt)}\n"
            + field_line(efield=efield, rho_f=rho_f, extra=extra_field)
            + f"fix int all epd/integrate {fix_extra}\n"
            + dump_lines(dump_every, "id x y z vx vy vz")
            + thermo_lines(nsteps, "step time dt") + f"run {nsteps}\n")
    res = run(deck, workdir)
    frames = read_dump(workdir / "dump.txt")
    t = np.array([fr["timestep"] for fr in frames], dtype=float) * dt
    x = np.array([positions(fr)[0] for fr in frames])
    v = np.array([velocities(fr)[0] for fr in frames])
    return res, t, x, v


@pytest.mark.parametrize("dt_over_tau,nsteps", [
    (0.01, 1000), (0.1, 200), (1.0, 50), (10.0, 20), (100.0, 1000)])
def test_free_particle_eq24_any_step(dt_over_tau, nsteps, tmp_path):
    """A free particle (no walls, no neighbours) under the constant field force follows Eq 24
    exactly whatever the step: at every step |v - v(t)| <= 1e-9 |v_inf| (v(t) = v_inf
    (1 - e^{-t/tau0}), the derivative of Eq 24) and |x - x(t)| <= 1e-9 |x(t)| component-wise,
    x(t) = v_inf [t - tau0 (1 - e^{-t/tau0})] from the origin (Eq 24; tau0 of Eq 25 with the
    added mass). For 1000 steps of 100 tau0 this includes the final displacement."""
    tau = tau0(FREE_R)
    dt = dt_over_tau * tau
    _, t, x, v = free_particle_run(tmp_path, dt, nsteps)
    vinf = v_inf_vec(FREE_E)
    assert len(t) == nsteps + 1 and np.all(x[0] == 0.0) and np.all(v[0] == 0.0)
    v_exact = ref.free_particle_velocity(t, vinf, tau)
    x_exact = ref.free_particle_position(t, 0.0, vinf, tau)
    verr = np.max(np.abs(v - v_exact)) / np.linalg.norm(vinf)
    assert verr <= EQ24_TOL, verr
    xerr = np.max(np.abs(x[1:] - x_exact[1:]) / np.abs(x_exact[1:]))
    assert xerr <= EQ24_TOL, xerr
    if dt_over_tau == 100.0:
        disp_err = np.abs(x[-1] - x_exact[-1]) / np.abs(x_exact[-1])
        assert np.all(disp_err <= EQ24_TOL), disp_err
        # sanity: the displacement is the overdamped one, v_inf (t - tau0), not v_inf t
        assert np.all(np.abs(x[-1] / (vinf * (t[-1] - tau)) - 1.0) <= 1e-12)


@pytest.mark.parametrize("dt_over_tau", [1e2, 1e4, 1e6])
def test_overdamped_limit_one_step(dt_over_tau, tmp_path):
    """dt >> tau0: after a single step the velocity is v_inf (e^{-dt/tau0} < 4e-44) and the
    position v_inf (dt - tau0) (Eq 24), both within 1e-9."""
    tau = tau0(FREE_R)
    dt = dt_over_tau * tau
    _, t, x, v = free_particle_run(tmp_path, dt, 1)
    vinf = v_inf_vec(FREE_E)
    assert np.max(np.abs(v[1] - vinf)) <= EQ24_TOL * np.linalg.norm(vinf), (v[1], vinf)
    x_exact = vinf * (dt - tau)
    assert np.max(np.abs(x[1] / x_exact - 1.0)) <= EQ24_TOL, (x[1], x_exact)


# ============================================================================================
# 2. added mass: in the inertia, not in gravity
# ============================================================================================
@pytest.mark.parametrize("rho_f", [0.0, RHO_F])
def test_added_mass_inertia_not_gravity(rho_f, tmp_path):
    """Field + gravity (g = -9.81 z), R = 5 um: the velocity at every step (dt = 0.3 tau0,
    30 steps) equals v_term (1 - e^{-t/tau0}) within 1e-9 |v_term| with
    v_term = v_inf + (m_p - rho_f V) g / (6 pi mu R) (Eq 3 + Eq 13: buoyancy, no added mass in
    gravity) and tau0 = 2 (rho_p + rho_f/2) R^2 / (9 mu) (Eq 25: added mass in the inertia).
    The check has power: added mass in gravity or no added mass in tau0 fail by > 1e-3."""
    R = 5e-6
    g = np.array([0.0, 0.0, -9.81])
    efield = (E_PAPER, 0.0, 0.0)
    tau = tau0(R, rho_f=rho_f)
    dt = 0.3 * tau
    _, t, x, v = free_particle_run(tmp_path, dt, 30, R=R, efield=efield, rho_f=rho_f,
                                   extra_field=f"gravity {vec(g)}")
    m_p = RHO_P * volume(R)
    gamma = 6.0 * math.pi * MU * R
    v_term = v_inf_vec(efield) + (m_p - rho_f * volume(R)) * g / gamma
    scale = np.linalg.norm(v_term)
    err = np.max(np.abs(v - ref.free_particle_velocity(t, v_term, tau))) / scale
    assert err <= EQ24_TOL, err
    x_exact = ref.free_particle_position(t, 0.0, v_term, tau)
    assert np.max(np.abs(x[1:] - x_exact[1:])) <= EQ24_TOL * np.max(np.abs(x_exact)), "x"
    if rho_f > 0.0:
        wrong_gravity = v_inf_vec(efield) + (m_p + 0.5 * rho_f * volume(R)
                                             - rho_f * volume(R)) * g / gamma
        wrong_tau = tau0(R, rho_f=0.0)
        bad1 = np.max(np.abs(v - ref.free_particle_velocity(t, wrong_gravity, tau))) / scale
        bad2 = np.max(np.abs(v - ref.free_particle_velocity(t, v_term, wrong_tau))) / scale
        assert bad1 > 1e-3 and bad2 > 1e-3, (bad1, bad2)


# ============================================================================================
# 3. adapt: time, overdamped approach to the electrode, vdW capture
# ============================================================================================
_WALL_CACHE: dict = {}


def wall_approach(root: Path, R, xfrac, substep="yes"):
    """Overdamped approach to the electrode xlo (x = 0): start at h0 = R (inside the Eq 21
    cut-off) with the local terminal velocity -v_inf/(1 + R/h0), deposit freeze at
    hmin = 1e-3 R; `substep yes` (the default: the lone particle takes sub-steps of its own)
    or `no` (the global adaptive step). Returns (result, thermo, deposition time, final x,
    number of steps)."""
    key = (R, xfrac, substep)
    if key in _WALL_CACHE:
        return _WALL_CACHE[key]
    wd = root / f"wall_R{R:g}_x{xfrac:g}_sub{substep}"
    wd.mkdir(parents=True, exist_ok=True)
    vinf = abs(v_inf_vec((E_PAPER, 0.0, 0.0))[0])
    h0, hmin = R, 1e-3 * R
    write_sphere_data(wd / "data.txt", ((0.0, 100 * R), (-10 * R, 10 * R), (-10 * R, 10 * R)),
                      [R], RHO_P, [[R + h0, 0.0, 0.0]], v=[[-vinf / (1.0 + R / h0), 0.0, 0.0]])
    tau = tau0(R)
    deck = (header("f p p", skin=R) + f"timestep {fmt(tau)}\n"
            + field_line(extra="wall xlo 0.0")
            + f"fix int all epd/integrate adapt {fmt(xfrac)} {fmt(1e-6 * tau)} 1e3 "
              f"deposit freeze hmin {fmt(hmin)} substep {substep} log dep.log\n"
            + "variable ndep equal f_int\n"
            + "fix stop all halt 1 v_ndep >= 1 error continue\n"
            + thermo_lines(1) + "run 100000\n"
            + "write_dump all custom final.txt id x vx f_int modify format float %.17g\n")
    res = run(deck, wd)
    th = res.thermo()
    frames = read_dump(wd / "final.txt")
    tdep = frames[-1]["f_int"][0]
    assert frames[-1]["vx"][0] == 0.0, "the deposited (frozen) sphere still moves"
    out = (res, th, tdep, frames[-1]["x"][0], int(th["Step"][-1]))
    _WALL_CACHE[key] = out
    return out


def overdamped_wall_time(R, h0, h):
    """(6 pi mu R)(1 + R/h) dh/dt = -6 pi mu R v_inf  =>  t = [(h0 - h) + R ln(h0/h)] / v_inf."""
    vinf = abs(v_inf_vec((E_PAPER, 0.0, 0.0))[0])
    return ((h0 - h) + R * math.log(h0 / h)) / vinf


@pytest.fixture(scope="module")
def wall_root(tmp_path_factory):
    return tmp_path_factory.mktemp("wall_approach")


def test_adapt_time_is_sum_of_steps(wall_root):
    """With adapt the step changes every step (R = 50 um wall approach, xfrac 0.05): the thermo
    `time` at step n equals the sum of the steps taken so far (the `dt` column, which is the
    step about to be taken) within 1e-12 relative; f_ID[1] (dt chosen for the next step)
    equals that dt; the deposition time lies within the last step."""
    res, th, tdep, _, nsteps = wall_approach(wall_root, 50e-6, 0.05, substep="no")
    t, dt, dnext = th["Time"], th["Dt"], th["f_int[1]"]
    assert len(np.unique(dt)) > nsteps // 2, "the step is not adapted"
    cum = np.concatenate([[0.0], np.cumsum(dt[:-1])])
    assert np.max(np.abs(t - cum) / np.maximum(cum, dt[0])) <= 1e-12
    assert np.array_equal(dnext, dt)
    assert t[-2] <= tdep <= t[-1], (t[-2], tdep, t[-1])


@pytest.mark.parametrize("substep", ["yes", "no"])
@pytest.mark.parametrize("R", [1e-6, 50e-6], ids=["R1um", "R50um"])
def test_adapt_wall_approach_converges(R, substep, wall_root):
    """Overdamped approach to the electrode from h0 = R to the deposition gap hmin = 1e-3 R
    (deposit freeze): the deposition time converges to t = [(h0 - h) + R ln(h0/h)] / v_inf
    (drag + Eq 19; inertia changes it by ~tau0 v_inf / (8 R) < 3e-6) at second order in
    xfrac (observed order between 1.7 and 2.5 over xfrac 0.1 -> 0.05 -> 0.025), and xfrac 0.05
    reaches 1e-3 within 1000 steps. The frozen particle sits at gap hmin (1e-12 R) with v = 0.
    Both with the global adaptive step and with the lone particle's own sub-steps."""
    h0, hmin = R, 1e-3 * R
    t_ref = overdamped_wall_time(R, h0, hmin)
    errs, steps = [], []
    for xfrac in (0.1, 0.05, 0.025):
        _, th, tdep, xfinal, n = wall_approach(wall_root, R, xfrac, substep)
        errs.append(abs(tdep / t_ref - 1.0))
        steps.append(n)
        assert abs((xfinal - R) - hmin) <= 1e-12 * R, (xfinal - R, hmin)
    orders = [math.log2(errs[k] / errs[k + 1]) for k in range(2)]
    assert all(1.7 <= p <= 2.5 for p in orders), (errs, orders)
    assert steps[1] <= 1000 and errs[1] <= 1e-3, (steps, errs)


def capture_reference_time(R, h0, h_end, E, both_free=False, A=A_H):
    """Overdamped head-on vdW capture of two spheres of radius R along the field.

    Target fixed (or deposited): (6 pi mu R + beta(h)) dh/dt = -(F_field + F_vdw(h)).
    Both free, no field, by symmetry v2 = -v1 = u: -F_vdw - beta (2u) - 6 pi mu R u = 0 and
    dh/dt = 2u, so (6 pi mu R + 2 beta) dh/dt = -2 F_vdw.
    beta of Eq 17 (Rr = R), F_vdw of Eq 16. t = integral over h from h_end to h0 (Gauss-Legendre
    in log h, 40 panels x 64 points)."""
    gamma = 6.0 * math.pi * MU * R
    f_field = gamma * abs(v_inf_vec((E, 0.0, 0.0))[0])
    c, k = (2.0, 2.0) if both_free else (1.0, 1.0)
    xs, ws = np.polynomial.legendre.leggauss(64)
    edges = np.linspace(math.log(h_end), math.log(h0), 41)
    total = 0.0
    for lo, hi in zip(edges[:-1], edges[1:]):
        u = 0.5 * (hi - lo) * xs + 0.5 * (hi + lo)
        h = np.exp(u)
        integrand = (gamma + c * ref.lubrication_beta(h, R, R, MU)) / (
            k * (f_field + ref.vdw_force_magnitude(h, R, R, A)))
        total += 0.5 * (hi - lo) * np.sum(ws * integrand * h)
    return total


def capture_run(workdir: Path, target, xfrac):
    """Sphere 2 (R = 5 um) captured by vdW (Eq 16) + field onto sphere 1 at gap 0.1 R, with
    adapt xfrac, dtmin = 1e-30 s (dtmin cannot rescue a collapsing step), deposit freeze at the
    default hmin. Returns (thermo, quadrature time to hmin, hmin)."""
    workdir.mkdir(parents=True, exist_ok=True)
    R = 5e-6
    h0 = 0.1 * R
    hdep = HMIN_DEFAULT
    free = target == "free"
    E = 0.0 if free else E_PAPER
    gamma = 6.0 * math.pi * MU * R
    f_field = gamma * abs(v_inf_vec((E, 0.0, 0.0))[0])
    f_vdw = float(ref.vdw_force_magnitude(h0, R, R, A_H))
    beta = float(ref.lubrication_beta(h0, R, R, MU))
    # start at the overdamped velocities of the initial gap
    if free:
        v1, v2 = f_vdw / (gamma + 2 * beta), -f_vdw / (gamma + 2 * beta)
    else:
        v1, v2 = 0.0, -(f_field + f_vdw) / (gamma + beta)
    box = ((0.0, 40 * R), (-10 * R, 10 * R), (-10 * R, 10 * R))
    if target == "deposited":
        x1 = R + 0.5 * hdep
        boundary, wall, group = "f p p", "wall xlo 0.0", "all"
    else:
        x1 = 20 * R
        boundary, wall, group = "p p p", "", ("mobile" if target == "fixed" else "all")
    x2 = x1 + 2 * R + h0
    write_sphere_data(workdir / "data.txt", box, [R, R], RHO_P, [[x1, 0, 0], [x2, 0, 0]],
                      v=[[v1, 0, 0], [v2, 0, 0]])
    t_ref = capture_reference_time(R, h0, hdep, E, both_free=free)
    stop = ("variable ndep equal f_int\nfix stop all halt 1 v_ndep >= 2 error continue\n"
            if target == "deposited" else
            f"variable t equal time\nfix stop all halt 1 v_t >= {fmt(1.5 * t_ref)} "
            "error continue\n")
    deck = (header(boundary, skin=R) + "group mobile id 2\n" + pair_lines()
            + f"timestep {fmt(tau0(R))}\n"
            + field_line(group, efield=(E, 0.0, 0.0), extra=wall)
            + f"fix int {group} epd/integrate adapt {fmt(xfrac)} 1e-30 1.0 deposit freeze "
              f"hmin {fmt(hdep)} log dep.log\n"
            + stop
            + "variable gap equal sqrt((x[2]-x[1])^2+(y[2]-y[1])^2+(z[2]-z[1])^2)-"
              f"{fmt(2 * R)}\n"
            + thermo_lines(1, "step time dt v_gap f_int") + "run 20000\n"
            + 'print "FINAL $(step) $(time:%.17g) $(dt:%.17g) $(v_gap:%.17g)"\n')
    res = run(deck, workdir)
    final = [ln.split() for ln in res.output.splitlines() if ln.startswith("FINAL ")][-1]
    end = dict(step=int(final[1]), time=float(final[2]), dt=float(final[3]),
               gap=float(final[4]))
    return res.thermo(), end, t_ref, hdep


def test_adapt_vdw_capture_onto_deposited(tmp_path):
    """Capture onto a deposited sphere (it starts within hmin of the electrode, so it is
    deposited at setup: time 0, touched -1): the mobile sphere deposits on it (touched = 1)
    within 10000 steps with the smallest step above 1e-12 s although dtmin = 1e-30 s; the
    deposition time converges to the overdamped quadrature of drag + Eq 17 + Eq 16 (at least
    first order: the error at xfrac 0.025 is <= 0.6 x the error at 0.05, which is <= 5 %;
    vdW is an explicit force, frozen over each step)."""
    errs = []
    for xfrac in (0.05, 0.025):
        wd = tmp_path / f"x{xfrac:g}"
        th, end, t_ref, _ = capture_run(wd, "deposited", xfrac)
        _, rows = read_deposition_log(wd / "dep.log")
        assert [(r[1], r[6]) for r in rows] == [(1, -1), (2, 1)], rows
        assert rows[0][0] == 0.0
        assert end["step"] <= 10000, end
        assert th["Dt"].min() >= 1e-12, th["Dt"].min()
        errs.append(abs(rows[1][0] / t_ref - 1.0))
    assert errs[0] <= 0.05 and errs[1] <= 0.6 * errs[0], errs


@pytest.mark.parametrize("target", ["fixed", "free"])
def test_adapt_vdw_capture_does_not_stall(target, tmp_path):
    """vdW capture without a deposition event, adapt 0.05, dtmin = 1e-30 s: onto a fixed sphere
    (not in the group: never moves, never deposited; field on), or between two free spheres
    (no field: pure vdW). The run must reach the physical time 1.5 x the overdamped quadrature
    time to hmin within 20000 steps, i.e. the adaptive step must not collapse as the gap
    closes, and the gap must have reached hmin (1e-6 relative) by then."""
    th, end, t_ref, hdep = capture_run(tmp_path, target, 0.05)
    assert end["time"] >= 1.5 * t_ref, (
        f"stalled: after {end['step']} steps time = {end['time']!r} s < {1.5 * t_ref!r} s, "
        f"dt = {end['dt']!r} s, gap = {end['gap']!r} m")
    assert th["v_gap"].min() <= hdep * (1.0 + 1e-6), "the spheres were not captured"


# ============================================================================================
# 4. deposition: freeze, on a deposited particle, outputs, log
# ============================================================================================
DEP_R = 5e-6
DEP_HMIN = 1e-8


def deposition_chain_data(workdir: Path):
    """1: gap 0.02 R to the electrode; 2: head-on behind it at gap 1.5 R (beyond the vdW and
    lubrication cut-off, so 1 deposits first); 3: far away, never deposits in the run."""
    R = DEP_R
    x1 = R + 0.02 * R
    X = [[x1, 0.0, 0.0], [x1 + 2 * R + 1.5 * R, 0.0, 0.0], [16 * R, 6 * R, 0.0]]
    write_sphere_data(workdir / "data.txt", ((0.0, 20 * R), (-10 * R, 10 * R), (-10 * R, 10 * R)),
                      [R, R, R], RHO_P, X, v=np.zeros((3, 3)))
    return np.array(X)


def deposition_chain_deck(halt="error continue", after="") -> str:
    return (header("f p p", skin=2e-6) + pair_lines()
            + "timestep 1e-4\n"
            + field_line(efield=(1e5, 0.0, 0.0), zeta=-0.02, extra="wall xlo 0.0")
            + f"fix int all epd/integrate adapt 0.1 1e-15 1.0 deposit freeze "
              f"hmin {fmt(DEP_HMIN)} log dep.log\n"
            + "variable ndep equal f_int\n"
            + f"fix stop all halt 1 v_ndep >= 2 {halt}\n"
            + dump_lines(1)
            + thermo_lines(1) + "run 100000\n" + after)


def test_deposit_freeze_chain_outputs_and_log(tmp_path):
    """deposit freeze: 1 deposits on the electrode (touched -1), then 2 on 1 (touched = 1);
    the run is stopped by fix halt on the scalar f_ID >= 2, the log is copied by `shell` while
    the fix is still alive (so it must already be flushed), then 30 more steps run.
    Checks: log = '#' header + one line per event, 7 columns 'time id radius x y z touched',
    time = per-atom f_ID exactly, radius = R, x y z = the frozen position exactly; the gap at
    the event is hmin (1e-6 relative); frozen atoms never move again (bitwise) and have v = 0;
    atom 3 keeps moving with f_ID = -1; scalar f_ID = 2."""
    deposition_chain_data(tmp_path)
    deck = deposition_chain_deck(after="shell cp dep.log snapshot.log\nunfix stop\nrun 30\n")
    res = run(deck, tmp_path)
    frames = read_dump(tmp_path / "dump.txt")
    head, rows = read_deposition_log(tmp_path / "dep.log")
    snap_head, snap_rows = read_deposition_log(tmp_path / "snapshot.log")
    assert len(head) == 1 and "time" in head[0] and "touched" in head[0]
    assert snap_rows == rows, "the log was not flushed when the events happened"
    assert [(r[1], r[6]) for r in rows] == [(1, -1), (2, 1)], rows
    last = frames[-1]
    P = positions(last)
    tdep = last["f_int"]
    for (t, aid, radius, x, y, z, _) in rows:
        k = aid - 1
        assert t == tdep[k] and radius == DEP_R
        assert np.array_equal(P[k], [x, y, z]), (P[k], (x, y, z))
    assert abs((P[0, 0] - DEP_R) / DEP_HMIN - 1.0) <= 1e-6
    gap12 = np.linalg.norm(P[1] - P[0]) - 2 * DEP_R
    assert abs(gap12 / DEP_HMIN - 1.0) <= 1e-6, gap12
    assert rows[0][0] < rows[1][0]
    assert tdep[2] == -1.0
    th_after = res.thermo(-1)
    assert np.all(th_after["f_int"] == 2.0)
    th_before = res.thermo(0)
    assert th_before["f_int"][0] == 0.0 and th_before["f_int"][-1] == 2.0
    # frozen from their events on: same position (bitwise), v = 0
    after = [fr for fr in frames if fr["timestep"] >= int(th_before["Step"][-1])]
    assert len(after) >= 30
    for fr in after:
        assert np.array_equal(positions(fr)[:2], P[:2])
        assert np.all(velocities(fr)[:2] == 0.0)
    x3 = np.array([positions(fr)[2] for fr in after])
    assert np.all(np.linalg.norm(np.diff(x3, axis=0), axis=1) > 0.0), "atom 3 stopped"


def test_deposition_log_after_hard_halt(tmp_path):
    """fix halt ... error hard ends LAMMPS with an error right after the second deposition:
    the deposition log exists and holds the header and both events with 7 columns."""
    deposition_chain_data(tmp_path)
    res = run(deposition_chain_deck(halt="error hard"), tmp_path, check=False)
    assert res.returncode != 0 and any("halt" in ln.lower() for ln in res.error_lines), (
        res.output[-2000:])
    head, rows = read_deposition_log(tmp_path / "dep.log")
    assert len(head) == 1
    assert [(r[1], r[6]) for r in rows] == [(1, -1), (2, 1)], rows
    assert all(r[0] > 0.0 and r[2] == DEP_R for r in rows)


@pytest.mark.parametrize("log", ["dep.log", "default", "none"])
def test_deposit_at_setup_within_hmin(log, tmp_path):
    """A sphere starting within hmin of the electrode (gap hmin/2) is deposited at setup:
    time 0 in the log and in f_ID, touched -1 (xlo), x y z its start position; another
    starting at 2 hmin is not deposited at setup. `log FILE` writes FILE, no log keyword
    writes deposition.ID.log, `log none` writes no log file at all."""
    R = 2e-6
    h = 1e-8
    X = [[R + 0.5 * h, 0, 0], [R + 2 * h, 6 * R, 0]]
    write_sphere_data(tmp_path / "data.txt", ((0, 20 * R), (-10 * R, 10 * R), (-10 * R, 10 * R)),
                      [R, R], RHO_P, X, v=np.zeros((2, 3)))
    log_kw = "" if log == "default" else f"log {log}"
    deck = (header("f p p", skin=R) + "timestep 1e-6\n" + field_line(extra="wall xlo 0.0")
            + f"fix int all epd/integrate deposit freeze hmin {fmt(h)} {log_kw}\n"
            + dump_lines(1) + thermo_lines(1) + "run 0\n")
    before = set(p.name for p in tmp_path.iterdir())
    run(deck, tmp_path)
    fr = read_dump(tmp_path / "dump.txt")[0]
    assert list(fr["f_int"]) == [0.0, -1.0]
    new_files = set(p.name for p in tmp_path.iterdir()) - before - {"log.lammps", "dump.txt",
                                                                    "in.test"}
    if log == "none":
        assert new_files == set(), new_files
        return
    name = "deposition.int.log" if log == "default" else log
    assert new_files == {name}, new_files
    _, rows = read_deposition_log(tmp_path / name)
    assert rows == [(0.0, 1, R, X[0][0], 0.0, 0.0, -1)], rows


CONTACT_KN = 1e-2        # N/m, hooke normal stiffness (soft: contact resolved by ~1e-4 s steps)
CONTACT_HMIN = 1e-8      # m, gap floor of the surface forces in the contact scene
CONTACT_GRAN = f"hooke {CONTACT_KN:.17g} 0.0 tangential linear_nohistory 1.0 0.3"


def contact_data(workdir: Path):
    """Sphere 1 at 0.02 R from the electrode, sphere 2 behind it, offset sideways by 0.3 R."""
    R = DEP_R
    X = np.array([[R + 0.02 * R, 0, 0], [3 * R + 0.3 * R, 0.3 * R, 0]])
    box = ((0.0, 8 * R), (-4 * R, 4 * R), (-4 * R, 4 * R))
    write_sphere_data(workdir / "data.txt", box, [R, R], RHO_P, X, v=np.zeros((2, 3)))
    return box


def contact_pair_coeffs() -> str:
    return (f"pair_coeff * * granular {CONTACT_GRAN}\npair_coeff * * epd/lubricate\n"
            f"pair_coeff * * epd/vdw {fmt(A_H)}\n")


def contact_head() -> str:
    return (header("f p p", skin=1e-6)
            + f"pair_style hybrid/overlay granular epd/lubricate {fmt(MU)} "
              f"hmin {fmt(CONTACT_HMIN)} epd/vdw hmin {fmt(CONTACT_HMIN)}\n"
            + contact_pair_coeffs() + "timestep 1e-6\n")


def contact_fixes() -> str:
    return (f"fix wall all wall/gran granular {CONTACT_GRAN} xplane 0.0 NULL\n"
            + field_line(efield=(1e5, 0, 0), zeta=-0.02,
                         extra=f"wall xlo 0.0 wall_hmin {fmt(CONTACT_HMIN)}")
            + "fix int all epd/integrate adapt 0.05 1e-15 1.0 deposit contact hmin 1e-9 "
              "log dep.log\n")


def test_deposit_contact_rolls_to_rest(tmp_path):
    """deposit contact: contacts are constraints at the gap hmin, not springs (the granular
    styles of the deck never engage). Particle 1 reaches the electrode (touched -1); particle 2,
    offset sideways by 0.3 R, lands on particle 1 (touched 1) and then rolls over it down to
    the electrode, where both rest: wall gaps and pair gap hmin, speeds zero to round-off. No
    overlap in any frame (wall or pair gap >= hmin), every speed <= V_max =
    (|F_field| + F_vdw(hmin)) / (6 pi mu R), all atoms inside the box."""
    R, E, zeta, hmin = DEP_R, 1e5, -0.02, 1e-9
    box = contact_data(tmp_path)
    deck = (contact_head() + contact_fixes()
            + dump_lines(20) + thermo_lines(500, extra="lost error") + "run 5000\n")
    run(deck, tmp_path)
    _, rows = read_deposition_log(tmp_path / "dep.log")
    assert sorted((r[1], r[6]) for r in rows) == [(1, -1), (2, 1)], rows
    frames = read_dump(tmp_path / "dump.txt")
    last = frames[-1]
    for (t, aid, *_rest) in rows:
        assert last["f_int"][aid - 1] == t and t > 0.0
    x2_at_touch = [r[3] for r in rows if r[1] == 2][0]
    P = np.array([positions(fr) for fr in frames])
    V = np.array([velocities(fr) for fr in frames])
    assert np.all(np.isfinite(P)) and np.all(np.isfinite(V))
    v_inf = abs(float(ref.v_inf(E, zeta, EPS_R, MU)))
    f_vdw = float(ref.vdw_force_magnitude(CONTACT_HMIN, R, R, A_H))
    v_max = v_inf + f_vdw / (6.0 * math.pi * MU * R)
    assert np.max(np.linalg.norm(V, axis=2)) <= v_max
    wall_gap = P[:, :, 0] - R
    pair_gap = np.linalg.norm(P[:, 0] - P[:, 1], axis=1) - 2 * R
    assert np.min(wall_gap) >= hmin * (1 - 1e-9), "overlap with the electrode"
    assert np.min(pair_gap) >= hmin * (1 - 1e-9), "pair overlap"
    # rolled down after landing on particle 1: at rest on the electrode beside it
    assert x2_at_touch > 2 * R
    np.testing.assert_allclose(wall_gap[-1], hmin, rtol=1e-6)
    assert pair_gap[-1] == pytest.approx(hmin, rel=1e-6)
    assert np.max(np.abs(V[-1])) <= 1e-12 * v_inf
    assert np.all(P[:, :, 0] >= box[0][0]) and np.all(P[:, :, 0] <= box[0][1])


# ============================================================================================
# 5. Brownian motion
# ============================================================================================
BROWN_R = 0.5e-6
BROWN_T = 300.0


def brownian_run(workdir: Path, n_atoms, dt, nsteps, every, seed=12345, nprocs=1):
    """Free spheres on a cubic lattice (spacing 20 R, periodic, no pair style, no field)."""
    workdir.mkdir(parents=True, exist_ok=True)
    R = BROWN_R
    k = int(math.ceil(n_atoms ** (1.0 / 3.0) - 1e-9))
    idx = np.array([(i, j, l) for i in range(k) for j in range(k) for l in range(k)][:n_atoms],
                   dtype=float)
    L = k * 20 * R
    write_sphere_data(workdir / "data.txt", ((0.0, L),) * 3, np.full(n_atoms, R), RHO_P,
                      (idx + 0.5) * 20 * R, v=np.zeros((n_atoms, 3)))
    deck = (header("p p p", skin=R) + f"timestep {fmt(dt)}\n"
            + field_line(efield=(0.0, 0.0, 0.0))
            + f"fix int all epd/integrate temperature {fmt(BROWN_T)} seed {seed}\n"
            + dump_lines(every, "id xu yu zu vx vy vz")
            + thermo_lines(nsteps, "step time") + f"run {nsteps}\n")
    run(deck, workdir, nprocs=nprocs)
    frames = read_dump(workdir / "dump.txt")
    X = np.array([np.stack([f["xu"], f["yu"], f["zu"]], 1) for f in frames])
    V = np.array([velocities(f) for f in frames])
    t = np.array([f["timestep"] for f in frames], dtype=float) * dt
    return t, X, V


@pytest.mark.parametrize("regime", ["overdamped", "inertial"])
def test_brownian_diffusion_and_equipartition(regime, tmp_path):
    """temperature 300 K, R = 0.5 um, rho_f 1000 (m_eff = m_p + m_a), many independent free
    spheres. The scheme holds the random force F_B (variance 2 kT gamma / dt per component)
    constant over a step and solves m dv/dt = F_B - gamma v exactly (tau = m_eff / gamma =
    tau0, a = dt / tau, e = exp(-a)): from rest, per component,
    <v^2>_n = (2D/dt) tanh(a/2) (1 - e^(2n)), i.e. kT/m_eff (1 - e^{-2t/tau}) for a << 1 and the
    step's mean velocity (variance 2D/dt) for a >> 1; the displacement over a stationary step
    has the variance (2D/dt) ((dt - r)^2 + r^2 tanh(a/2)), r = tau (1 - e), and over long
    intervals D' the continuum's 2D (D' - tau (1 - e^{-D'/tau})), D = kT/(6 pi mu R).
    Both within 3 %:
    - overdamped: dt = 100 tau, 1000 spheres x 60 steps, every step is an independent sample;
    - inertial: dt = 0.05 tau, 2000 spheres x 1200 steps, sampled every 2 tau, displacements
      from t >= 6 tau (velocity variance then within 1e-5 of equilibrium).
    Statistical error of the estimates: <= 0.6 % (sqrt(2/n_samples))."""
    R = BROWN_R
    tau = m_eff(R) / (6.0 * math.pi * MU * R)
    assert tau == pytest.approx(tau0(R), rel=1e-14)
    kT = KB * BROWN_T
    D = kT / (6.0 * math.pi * MU * R)
    if regime == "overdamped":
        n_atoms, s, nsteps, every, first = 1000, 100.0, 60, 1, 1
    else:
        n_atoms, s, nsteps, every, first = 2000, 0.05, 1200, 40, 3
    dt = s * tau
    t, X, V = brownian_run(tmp_path, n_atoms, dt, nsteps, every)
    v2 = (V[1:] ** 2).sum(axis=2).mean(axis=1)
    v2_pred = 3.0 * (2.0 * D / dt) * math.tanh(s / 2.0) * -np.expm1(-2.0 * t[1:] / tau)
    ratio_v2 = np.mean(v2 / v2_pred)
    assert abs(ratio_v2 - 1.0) <= 0.03, ratio_v2
    if regime == "inertial":
        assert abs(ratio_v2 * math.tanh(s / 2.0) / (s / 2.0) - 1.0) <= 0.03    # kT / m_eff
    dX = np.diff(X, axis=0)[first:]
    interval = every * dt
    if every == 1:
        r = tau * -math.expm1(-s)
        var_pred = 2.0 * D / dt * ((dt - r) ** 2 + r * r * math.tanh(s / 2.0))
    else:
        var_pred = 2.0 * D * (interval - tau * -math.expm1(-interval / tau))
    ratio_D = np.mean(dX**2) / var_pred
    assert abs(ratio_D - 1.0) <= 0.03, ratio_D
    # no drift: the mean displacement is zero within 5 standard errors
    se = math.sqrt(var_pred / dX[..., 0].size)
    assert np.all(np.abs(dX.reshape(-1, 3).mean(axis=0)) <= 5 * se)


def test_brownian_reproducible_and_rank_independent(tmp_path):
    """Same seed: identical positions and velocities (bitwise) in two 1-rank runs and in a
    2-rank run (counter-based noise keyed by seed, atom id and step); another seed: every
    atom ends elsewhere."""
    tau = tau0(BROWN_R)
    runs = {}
    for name, seed, nprocs in [("a", 7, 1), ("b", 7, 1), ("mpi", 7, 2), ("other", 8, 1)]:
        _, X, V = brownian_run(tmp_path / name, 64, tau, 20, 20, seed=seed, nprocs=nprocs)
        runs[name] = (X[-1], V[-1])
    for name in ("b", "mpi"):
        assert np.array_equal(runs[name][0], runs["a"][0]), name
        assert np.array_equal(runs[name][1], runs["a"][1]), name
    assert np.all(np.any(runs["other"][0] != runs["a"][0], axis=1))


# ============================================================================================
# 6. newton on/off, 1 vs 2 ranks, CG diagnostics
# ============================================================================================
def cluster_scene(seed=7, log_gaps=(-2.5, -0.3), head_gaps=(0.002, 0.05)):
    """Four chains of five spheres (R = 3..8 um) heading for the electrode xlo: the first of
    each chain at 0.002-0.05 R from it, neighbours at gaps 10^-2.5 .. 10^-0.3 max(R) in
    oblique directions (lubricated free-free pairs with off-diagonal resistances: the PCG
    path). The box is split at x = 35 um on 2 ranks, through the chains."""
    rng = np.random.default_rng(seed)
    R, X = [], []
    for y, z in [(-40e-6, -40e-6), (40e-6, -40e-6), (-40e-6, 40e-6), (40e-6, 40e-6)]:
        r = rng.uniform(3e-6, 8e-6)
        x = np.array([r * (1.0 + rng.uniform(*head_gaps)), y, z])
        R.append(r)
        X.append(x.copy())
        for _ in range(4):
            r2 = rng.uniform(3e-6, 8e-6)
            u = np.array([1.0, rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4)])
            u /= np.linalg.norm(u)
            g = max(r, r2) * 10 ** rng.uniform(*log_gaps)
            x = x + u * (r + r2 + g)
            r = r2
            R.append(r)
            X.append(x.copy())
    return np.array(R), np.array(X)


CLUSTER_BOX = ((0.0, 70e-6), (-100e-6, 100e-6), (-100e-6, 100e-6))


def cluster_fixes(xfrac=0.05, extra="") -> str:
    return (field_line(efield=(1e5, 0.0, 0.0), zeta=-0.02,
                       extra="gravity 0 -9.81 0 wall xlo 0.0")
            + f"fix int all epd/integrate adapt {fmt(xfrac)} 1e-15 1.0 deposit freeze hmin 1e-8 "
              f"log dep.log {extra}\n")


def cluster_run(workdir: Path, newton="on", nprocs=1, nsteps=150, vdw=True, extra=""):
    workdir.mkdir(parents=True, exist_ok=True)
    R, X = cluster_scene()
    write_sphere_data(workdir / "data.txt", CLUSTER_BOX, R, RHO_P, X, v=np.zeros_like(X))
    deck = (header("f p p", skin=2e-6, newton=newton, extra="processors * 1 1")
            + pair_lines(vdw=True, A=A_H if vdw else 0.0) + "timestep 1e-4\n"
            + cluster_fixes(extra=extra) + dump_lines(nsteps) + thermo_lines(1)
            + f"run {nsteps}\n")
    res = run(deck, workdir, nprocs=nprocs)
    return res, read_dump(workdir / "dump.txt")[-1]


def assert_per_atom_agree(a, b, X0, tol, what=""):
    """Positions: |x_a - x_b| <= tol |x_b - x0| per atom (relative to the displacement);
    velocities: <= tol max |v|; deposition times: <= tol t (or both -1)."""
    Pa, Pb = positions(a), positions(b)
    disp = np.linalg.norm(Pb - X0, axis=1)
    assert np.all(disp > 0.0)
    dx = np.linalg.norm(Pa - Pb, axis=1) / disp
    assert np.max(dx) <= tol, f"{what}: positions differ by {np.max(dx):.3g} (relative)"
    Va, Vb = velocities(a), velocities(b)
    vs = np.max(np.linalg.norm(Vb, axis=1))
    assert np.max(np.linalg.norm(Va - Vb, axis=1)) <= tol * vs, f"{what}: velocities"
    ta, tb = a["f_int"], b["f_int"]
    assert np.array_equal(ta < 0, tb < 0), f"{what}: different atoms deposited"
    dep = tb >= 0
    assert np.all(np.abs(ta[dep] - tb[dep]) <= tol * tb[dep]), f"{what}: deposition times"


def test_newton_and_ranks_agree(tmp_path):
    """The cluster scene (vdW, lubrication with free-free pairs, walls, gravity, adapt 0.05,
    deposit freeze), 150 steps: newton on/off on 1 and 2 ranks give the same per-atom
    positions, velocities and deposition times within 1e-10 relative; the CG path was used
    (f_ID[4] > 0 and f_ID[2] > 0) and at least one atom deposited during the run."""
    _, X0 = cluster_scene()
    out = {}
    for newton in ("on", "off"):
        for nprocs in (1, 2):
            res, last = cluster_run(tmp_path / f"{newton}{nprocs}", newton, nprocs)
            th = res.thermo()
            assert th["f_int[4]"].max() > 0 and th["f_int[2]"].max() > 0
            assert th["f_int"][-1] >= 1
            out[(newton, nprocs)] = (th, last)
    base_th, base = out[("on", 1)]
    for key, (th, last) in out.items():
        assert_per_atom_agree(last, base, X0, AGREE_TOL, what=str(key))
        assert abs(th["Time"][-1] / base_th["Time"][-1] - 1.0) <= AGREE_TOL
        assert np.array_equal(th["f_int[4]"], base_th["f_int[4]"]), key


def test_cg_diagnostics(tmp_path):
    """Global vector of the spec: f_ID[4] = number of lubricated pairs of two free atoms
    (pairs with h <= max(Ri, Rj), counted by the numpy reference on the initial configuration:
    step 0 thermo), f_ID[3] = CG relative residual <= cg_tol (default 1e-14; 1e-8 when set,
    which must not need more iterations), f_ID[2] > 0 iterations."""
    R, X = cluster_scene()
    i, j = np.triu_indices(len(R), 1)
    h = np.linalg.norm(X[i] - X[j], axis=1) - R[i] - R[j]
    npairs = int(np.count_nonzero(h <= np.maximum(R[i], R[j])))
    res, _ = cluster_run(tmp_path / "default", nsteps=20)
    th = res.thermo()
    assert th["f_int[2]"][1:].min() > 0
    assert th["f_int[3]"].max() <= 1e-14
    res2, _ = cluster_run(tmp_path / "loose", nsteps=20, extra="cg_tol 1e-8")
    th2 = res2.thermo()
    assert th2["f_int[3]"].max() <= 1e-8
    assert th2["f_int[2]"].max() <= th["f_int[2]"].max()
    assert th["f_int[4]"][0] == npairs, (
        f"f_ID[4] = {th['f_int[4]'][0]:g} at step 0, expected {npairs} free-free lubricated pairs")


# ============================================================================================
# 7. restart
# ============================================================================================
def restart_scene():
    """The cluster scene with gaps 0.1-0.5 max(R) between chain members, plus a lone sphere
    (R = 5 um) between the chains at 3e-8 m from the electrode: depositions at steps 2, 50
    (before the restart at step 60) and 76 (after it)."""
    R, X = cluster_scene(log_gaps=(-1.0, -0.3), head_gaps=(0.002, 0.05))
    return np.append(R, 5e-6), np.vstack([X, [5e-6 + 3e-8, 0.0, 0.0]])


def restart_case(workdir: Path, vdw: bool, n1=60, n2=40):
    R, X = restart_scene()
    A = A_H if vdw else 0.0
    for d in ("full", "split"):
        (workdir / d).mkdir(parents=True, exist_ok=True)
        write_sphere_data(workdir / d / "data.txt", CLUSTER_BOX, R, RHO_P, X, v=np.zeros_like(X))
    head = header("f p p", skin=2e-6, newton="off") + pair_lines(A=A) + "timestep 1e-4\n"
    out = thermo_lines(1)
    final = "write_dump all custom {} id x y z vx vy vz f_int modify format float %.17g sort id\n"
    full = run(head + cluster_fixes() + out + f"run {n1 + n2}\n" + final.format("end.txt"),
               workdir / "full")
    first = run(head + cluster_fixes() + out + f"run {n1}\n" + final.format("mid.txt")
                + "write_restart state.restart\n", workdir / "split", log="log.first")
    # after read_restart: hybrid/overlay needs its pair_coeff again; neighbor settings and the
    # newton setting are not restored by LAMMPS (newton must come before read_restart);
    # comm_modify vel yes is restored; the fixes are re-specified with the same IDs so that
    # their per-atom state (deposition times, ...) is restored
    second = run("newton off\nread_restart state.restart\n"
                 "pair_coeff * * epd/lubricate\n" f"pair_coeff * * epd/vdw {fmt(A)}\n"
                 "neighbor 2e-6 bin\nneigh_modify every 1 delay 0 check yes\n"
                 + cluster_fixes() + out + f"run {n2}\n" + final.format("end.txt"),
                 workdir / "split")
    return X, full, first, second


@pytest.mark.parametrize("vdw", [False, True], ids=["lubrication-only", "with-vdw"])
def test_restart_continues_exactly(vdw, tmp_path):
    """restart_scene(): 60 steps, write_restart, a new LAMMPS run with `newton off` (LAMMPS
    does not restore it) + read_restart + the fixes re-specified, 40 more steps (adapt on,
    deposit freeze) = an unbroken 100-step run: the same steps (1e-9), positions within 1e-12
    relative to the displacement, the same `time` (1e-12), deposition times equal (1e-12),
    including one deposited before the restart (state carried over) and one after it."""
    X0, full, first, second = restart_case(tmp_path, vdw)
    a = read_dump(tmp_path / "full" / "end.txt")[-1]
    b = read_dump(tmp_path / "split" / "end.txt")[-1]
    mid = read_dump(tmp_path / "split" / "mid.txt")[-1]
    assert "attributes: full, newton off" in second.output
    assert np.any(mid["f_int"] >= 0), "no deposition before the restart"
    assert np.any((a["f_int"] >= 0) & (mid["f_int"] < 0)), "no deposition after the restart"
    assert np.array_equal(b["f_int"][mid["f_int"] >= 0], mid["f_int"][mid["f_int"] >= 0])
    tf, ts = full.thermo(), second.thermo()
    assert_same_steps(tf, ts, "restart")
    assert abs(ts["Time"][-1] / tf["Time"][-1] - 1.0) <= RESTART_TOL, (ts["Time"][-1],
                                                                      tf["Time"][-1])
    assert_per_atom_agree(b, a, X0, RESTART_TOL, what="restart")


def assert_same_steps(tf, ts, what, tol=1e-9):
    """The adaptive step sequence of a continued run equals the unbroken one from its start
    (within 1e-9: round-off from another summation order after read_restart is allowed, a
    different step bound is not); reports the first deviating step."""
    n1 = int(ts["Step"][0])
    dev = np.abs(ts["Dt"] / tf["Dt"][n1:n1 + len(ts["Dt"])] - 1.0)
    k = int(np.argmax(dev > tol))
    assert dev[k] <= tol, (
        f"{what}: step {n1 + k}: dt {ts['Dt'][k]!r} in the continued run, "
        f"{tf['Dt'][n1 + k]!r} unbroken")


def test_second_run_command_keeps_lubrication(tmp_path):
    """Two free spheres (R = 5 um) approaching head-on at gap 0.2 R (pair lubrication, Eq 17,
    coupled by the PCG solve), fixed dt = 0.1 tau0: `run 3` + `run 3` must equal `run 6`
    (velocities within 1e-12, every step's f_ID[4] the same)."""
    R = 5e-6
    X = [[40e-6, 50e-6, 50e-6], [40e-6 + 2.2 * R, 50e-6, 50e-6]]
    V = [[0.0, 0.0, 0.0], [-1e-3, 0.0, 0.0]]
    out = {}
    for name, runs in (("one", "run 6\n"), ("two", "run 3\nrun 3\n")):
        wd = tmp_path / name
        wd.mkdir()
        write_sphere_data(wd / "data.txt", ((0, 1e-4),) * 3, [R, R], RHO_P, X, v=V)
        deck = (header("p p p", skin=1e-6) + pair_lines(vdw=False)
                + f"timestep {fmt(0.1 * tau0(R))}\n" + field_line(efield=(0, 0, 0))
                + "fix int all epd/integrate log none\n"
                + "variable v2 equal vx[2]\n"
                + thermo_lines(1, "step f_int[4] v_v2") + runs)
        res = run(deck, wd)
        rows = {}
        for k in range(len(LogFile(str(res.log)).runs)):
            th = res.thermo(k)
            for st, n, v in zip(th["Step"], th["f_int[4]"], th["v_v2"]):
                rows[int(st)] = (n, v)
        out[name] = rows
    for st in range(7):
        n1, v1 = out["one"][st]
        n2, v2 = out["two"][st]
        assert n2 == n1 and abs(v2 - v1) <= 1e-12 * abs(v1), (
            f"step {st}: f_ID[4] {n2:g} vs {n1:g}, vx {v2!r} vs {v1!r} (second run vs one run)")


def test_restart_in_granular_contact(tmp_path):
    """The contact scene of test_deposit_contact_granular (both spheres resting in GRANULAR
    contact on the electrode after ~2000 steps, the step then set by the contact stiffness),
    3000 steps unbroken vs write_restart at step 2500 + read_restart + 500 steps: the same
    steps (1e-9), the same `time` (1e-12) and positions (1e-12 relative to the displacement)."""
    final = "write_dump all custom {} id x y z vx vy vz f_int modify format float %.17g sort id\n"
    out = thermo_lines(1)
    for d in ("full", "split"):
        (tmp_path / d).mkdir()
        contact_data(tmp_path / d)
    X0 = positions(read_dump_data_positions(tmp_path / "full" / "data.txt"))
    full = run(contact_head() + contact_fixes() + out + "run 3000\n" + final.format("end.txt"),
               tmp_path / "full")
    run(contact_head() + contact_fixes() + out + "run 2500\nwrite_restart state.restart\n",
        tmp_path / "split", log="log.first")
    second = run("read_restart state.restart\n" + contact_pair_coeffs()
                 + "neighbor 1e-6 bin\nneigh_modify every 1 delay 0 check yes\n"
                 + contact_fixes() + out + "run 500\n" + final.format("end.txt"),
                 tmp_path / "split")
    tf, ts = full.thermo(), second.thermo()
    assert_same_steps(tf, ts, "restart in contact")
    assert abs(ts["Time"][-1] / tf["Time"][-1] - 1.0) <= RESTART_TOL
    a = read_dump(tmp_path / "full" / "end.txt")[-1]
    b = read_dump(tmp_path / "split" / "end.txt")[-1]
    assert_per_atom_agree(b, a, X0, RESTART_TOL, what="restart in contact")


@pytest.mark.parametrize("how", ["read_restart", "second-run-command"])
def test_continued_run_dense_vdw(how, tmp_path):
    """The dense cluster scene (gaps down to 10^-2.5 max(R), vdW + lubrication, adapt 0.05),
    200 steps unbroken vs split at steps 60, 130 and 160 (where different step bounds are
    binding): continued with write_restart / read_restart in a new LAMMPS run, or simply with a
    second `run` command in the same deck. Each continued run must take the same steps
    (dt within 1e-9) and end at the same positions (1e-12 relative to the displacement)."""
    R, X = cluster_scene()
    nsteps = 200
    final = "write_dump all custom {} id x y z vx vy vz f_int modify format float %.17g sort id\n"
    head = header("f p p", skin=2e-6) + pair_lines() + "timestep 1e-4\n"
    (tmp_path / "full").mkdir()
    write_sphere_data(tmp_path / "full" / "data.txt", CLUSTER_BOX, R, RHO_P, X,
                      v=np.zeros_like(X))
    full = run(head + cluster_fixes() + thermo_lines(1) + f"run {nsteps}\n"
               + final.format("end.txt"), tmp_path / "full")
    tf = full.thermo()
    a = read_dump(tmp_path / "full" / "end.txt")[-1]
    for n1 in (60, 130, 160):
        wd = tmp_path / f"split{n1}"
        wd.mkdir()
        write_sphere_data(wd / "data.txt", CLUSTER_BOX, R, RHO_P, X, v=np.zeros_like(X))
        if how == "read_restart":
            run(head + cluster_fixes() + thermo_lines(1) + f"run {n1}\n"
                + "write_restart state.restart\n", wd, log="log.first")
            second = run("read_restart state.restart\npair_coeff * * epd/lubricate\n"
                         f"pair_coeff * * epd/vdw {fmt(A_H)}\n"
                         "neighbor 2e-6 bin\nneigh_modify every 1 delay 0 check yes\n"
                         + cluster_fixes() + thermo_lines(1) + f"run {nsteps - n1}\n"
                         + final.format("end.txt"), wd)
            ts = second.thermo()
        else:
            res = run(head + cluster_fixes() + thermo_lines(1) + f"run {n1}\n"
                      f"run {nsteps - n1}\n" + final.format("end.txt"), wd)
            ts = res.thermo(-1)
        assert_same_steps(tf, ts, f"{how} at step {n1}")
        b = read_dump(wd / "end.txt")[-1]
        assert_per_atom_agree(b, a, X, RESTART_TOL, what=f"{how} at step {n1}")


# ============================================================================================
# 8. bad input
# ============================================================================================
CRASH_PATTERNS = ("Segmentation fault", "segmentation fault", "exited on signal",
                  "BAD TERMINATION", "signal 11", "core dumped", "Traceback",
                  "terminate called", "double free", "corrupted")

_OK_FIX = "fix int all epd/integrate adapt 0.1 1e-12 1e-3 deposit freeze hmin 1e-9 log none"


def bad_input_deck(fix=_OK_FIX, field=True, field_group="all", comm=True, pair=True,
                   units="si", atom_style="sphere", two_fields=False) -> str:
    fline = (f"fix epd {field_group} epd/field efield 100 0 0 zeta -1e-3 viscosity 1e-3 "
             "permittivity 78 wall xlo 0.0") if field else ""
    if two_fields:
        fline += "\nfix epd2 all epd/field efield 100 0 0 zeta -1e-3 viscosity 1e-3 permittivity 78"
    per_type = ("set type 1 diameter 2e-5 density 2500" if atom_style == "sphere"
                else "mass 1 1e-12")
    return f"""units {units}
atom_style {atom_style}
boundary f p p
region box block 0 1e-4 0 1e-4 0 1e-4
create_box 1 box
create_atoms 1 single 4e-5 5e-5 5e-5
create_atoms 1 single 6.2e-5 5e-5 5e-5
{per_type}
group one id 1
neighbor 1e-6 bin
{"comm_modify vel yes" if comm else ""}
timestep 1e-9
{"pair_style epd/vdw" if pair else ""}
{"pair_coeff * * 5e-20" if pair else ""}
{fline}
{fix}
run 10
"""


BAD_CASES = {
    # name: (deck kwargs, regexes that the ERROR line must contain besides epd/integrate)
    "unknown-keyword": (dict(fix="fix int all epd/integrate foo 1"), [r"\bfoo\b"]),
    "adapt-xfrac-zero": (dict(fix="fix int all epd/integrate adapt 0 1e-12 1e-3"), [r"xfrac"]),
    "adapt-xfrac-negative": (dict(fix="fix int all epd/integrate adapt -0.1 1e-12 1e-3"),
                             [r"xfrac"]),
    "adapt-xfrac-one": (dict(fix="fix int all epd/integrate adapt 1 1e-12 1e-3"), [r"xfrac"]),
    "adapt-xfrac-above-one": (dict(fix="fix int all epd/integrate adapt 1.5 1e-12 1e-3"),
                              [r"xfrac"]),
    "adapt-dtmin-zero": (dict(fix="fix int all epd/integrate adapt 0.1 0 1e-3"), [r"dtmin"]),
    "adapt-dtmin-negative": (dict(fix="fix int all epd/integrate adapt 0.1 -1e-12 1e-3"),
                             [r"dtmin"]),
    "adapt-dtmax-below-dtmin": (dict(fix="fix int all epd/integrate adapt 0.1 1e-6 1e-9"),
                                [r"dtmax"]),
    "adapt-missing-values": (dict(fix="fix int all epd/integrate adapt 0.1"), [r"adapt|dtmin"]),
    "adapt-non-numeric": (dict(fix="fix int all epd/integrate adapt 0.1 small 1e-3"),
                          [r"dtmin|small"]),
    "deposit-foo": (dict(fix="fix int all epd/integrate deposit foo"), [r"deposit", r"foo"]),
    "deposit-missing": (dict(fix="fix int all epd/integrate deposit"), [r"deposit"]),
    "hmin-zero": (dict(fix="fix int all epd/integrate hmin 0"), [r"hmin"]),
    "hmin-negative": (dict(fix="fix int all epd/integrate hmin -1e-9"), [r"hmin"]),
    "hmin-missing": (dict(fix="fix int all epd/integrate hmin"), [r"hmin"]),
    "temperature-without-seed": (dict(fix="fix int all epd/integrate temperature 300"),
                                 [r"temperature", r"seed"]),
    "temperature-negative": (dict(fix="fix int all epd/integrate temperature -1 seed 5"),
                             [r"temperature"]),
    "seed-zero": (dict(fix="fix int all epd/integrate temperature 300 seed 0"), [r"seed"]),
    "range-zero": (dict(fix="fix int all epd/integrate range 0"), [r"range"]),
    "cg-tol-zero": (dict(fix="fix int all epd/integrate cg_tol 0"), [r"cg_tol"]),
    "log-missing": (dict(fix="fix int all epd/integrate log"), [r"\blog\b"]),
    "friction-negative": (dict(fix="fix int all epd/integrate friction -1"),
                          [r"\bfriction must be >= 0, got -1"]),
    "friction-nonnumeric": (dict(fix="fix int all epd/integrate friction abc"),
                            [r"\bfriction\b", r"\babc\b"]),
    "friction-missing": (dict(fix="fix int all epd/integrate friction"), [r"\bfriction\b"]),
    "friction-with-freeze": (dict(fix="fix int all epd/integrate deposit freeze friction 0.3"),
                             [r"\bfriction\b", r"deposit contact"]),
    "sleep-negative": (dict(fix="fix int all epd/integrate deposit contact sleep -1"),
                       [r"\bsleep must be an integer", r"-1"]),
    "sleep-fraction": (dict(fix="fix int all epd/integrate deposit contact sleep 2.5"),
                       [r"\bsleep\b", r"2\.5"]),
    "sleep-nonnumeric": (dict(fix="fix int all epd/integrate deposit contact sleep often"),
                         [r"\bsleep\b", r"\boften\b"]),
    "sleep-missing": (dict(fix="fix int all epd/integrate deposit contact sleep"), [r"\bsleep\b"]),
    "sleep-with-temperature": (dict(fix="fix int all epd/integrate deposit contact sleep 10 "
                                        "temperature 300 seed 5"),
                               [r"\bsleep\b", r"temperature"]),
    "no-epd-field": (dict(field=False), [r"epd/field"]),
    "two-epd-fields": (dict(two_fields=True), [r"epd/field"]),
    "atom-not-in-field-group": (dict(field_group="one"), [r"epd/field", r"group"]),
    "no-comm-vel": (dict(comm=False, pair=False), [r"comm_modify vel yes|velocit"]),
    "units-metal": (dict(units="metal", field=False, pair=False), [r"\bunits\b", r"\bsi\b"]),
    "atom-style-atomic": (dict(atom_style="atomic", field=False, pair=False),
                          [r"radius|sphere"]),
}

MPI_BAD_CASES = ["atom-not-in-field-group", "no-epd-field", "no-comm-vel", "adapt-xfrac-zero"]


def run_bad(deck, workdir, nprocs=1):
    try:
        return run_lammps(deck, workdir, nprocs=nprocs, timeout=60, check=False)
    except subprocess.TimeoutExpired:
        pytest.fail(f"LAMMPS did not finish within 60 s (hang) in {workdir}")


def assert_clean_error(res, patterns, style="epd/integrate"):
    assert 0 <= res.returncode < 128, f"crash (rc={res.returncode}):\n{res.output[-3000:]}"
    for pat in CRASH_PATTERNS:
        assert pat not in res.output, f"crash marker {pat!r}:\n{res.output[-3000:]}"
    tail = "\n".join(res.output.splitlines()[-15:])
    assert res.returncode != 0, f"expected an error; output tail:\n{tail}"
    errors = res.error_lines
    assert errors, f"no ERROR line; output tail:\n{tail}"
    text = "\n".join(re.sub(r"\s*\([^()]*\.(?:cpp|h):\d+\)", "", ln) for ln in errors)
    assert style in text, f"ERROR does not name {style}: {text}"
    for pat in patterns:
        assert re.search(pat, text, flags=re.IGNORECASE), f"ERROR lacks {pat!r}: {text}"


def test_bad_input_base_deck_runs(tmp_path):
    """The unmodified bad-input deck runs, so every failure below comes from its one change."""
    res = run_bad(bad_input_deck(), tmp_path)
    assert res.returncode == 0 and not res.error_lines, res.output[-3000:]


@pytest.mark.parametrize("case", list(BAD_CASES))
def test_bad_input(case, tmp_path):
    kwargs, patterns = BAD_CASES[case]
    assert_clean_error(run_bad(bad_input_deck(**kwargs), tmp_path), patterns)


@pytest.mark.parametrize("case", MPI_BAD_CASES)
def test_bad_input_mpi(case, tmp_path):
    kwargs, patterns = BAD_CASES[case]
    assert_clean_error(run_bad(bad_input_deck(**kwargs), tmp_path, nprocs=2), patterns)
