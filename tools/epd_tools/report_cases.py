"""`epd report` cases 1-3: free speed-up, approach to the electrode, head-on approach."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from . import core
from .deplog import read_deposition_log_if_present
from .report_common import (HCAP, HMIN, MAX_EXPLICIT_STEPS, SCENE, V_INF, Row, crossing_time,
                            fmt_steps, loop, run_lmp, tau0, um)
from .runner import LmpRun


# --- case 1: free speed-up ---------------------------------------------------------------------
def case1(out: Path, quick: bool, log) -> list[Row]:
    rows: list[Row] = []
    radii = [5e-6] if quick else [1e-6, 5e-6, 50e-6]
    tend = 10.0
    explicit = [0.3, 0.03, 0.003, 1e-5] if quick else \
        [0.3, 0.1, 0.03, 0.01, 0.003, 0.001, 1e-4, 1e-5, 5e-6]
    fixed = [1.0] if quick else [1.0, 0.3, 0.1]
    adapt = [0.1] if quick else [0.1, 0.01]
    for radius in radii:
        case = f"1 speed-up R={um(radius)}"
        tau = tau0(radius)
        ladder = [("explicit", "dt/tau0", p) for p in explicit] + \
                 [("fixed", "dt/tau0", p) for p in fixed] + [("adapt", "xfrac", p) for p in adapt]
        for scheme, pname, p in ladder:
            row = Row(case, 1, scheme, pname, p, series=f"{scheme} R={um(radius)}")
            nsteps = round(tend / p) if scheme != "adapt" else math.nan
            if scheme == "explicit" and nsteps > MAX_EXPLICIT_STEPS:
                row.status, row.steps = "not run", nsteps
                row.note = f"not run: would need {fmt_steps(nsteps)} steps"
                rows.append(row)
                continue
            variables = {"scheme": scheme, "R": radius, "tend_tau0": tend,
                         "nthermo": max(1, int(nsteps) // 200) if scheme != "adapt" else 1}
            if scheme == "adapt":
                variables.update(xfrac=p, dtmax_tau0=1.0)
            else:
                variables["dt_tau0"] = p
            res = run_lmp("in.speedup", out / "work" / "case1" / f"R{um(radius)}_{scheme}_{p:g}",
                          variables)
            rows.append(finish_speedup(row, res, tau))
            log(rows[-1])
    return rows


def finish_speedup(row: Row, res: LmpRun, tau: float) -> Row:
    row.wall_s = res.wall_s
    if not res.ok:
        row.status, row.note = res.failure()
        return row
    row.loop_time_s, row.steps = loop(res)
    th = res.thermo()
    t, x, v = th["Time"], th["v_xp"], th["v_vp"]
    v_exact = -V_INF * (1.0 - np.exp(-t / tau))                        # d/dt of Eq 24
    x_exact = V_INF * tau * (1.0 - np.exp(-t / tau)) - V_INF * t       # Eq 24, x0 = 0
    row.error = float(np.max(np.abs(v - v_exact)) / V_INF)
    xerr = float(np.max(np.abs(x - x_exact)) / (V_INF * tau))
    row.note = f"max |x - x_Eq24|/(v_inf tau0) = {xerr:.2e}; t_end = {t[-1] / tau:.3g} tau0"
    return row


# --- case 2: overdamped approach to the electrode ----------------------------------------------
def wall_tref(radius: float, h0: float, h: float) -> float:
    """[(h0 - h) + R ln(h0/h)] / v_inf: drag + electrode lubrication, through the core."""
    return float(core.wall_approach_time(SCENE, radius, h0, h))


def case2(out: Path, quick: bool, log) -> list[Row]:
    rows: list[Row] = []
    radii = [50e-6] if quick else [1e-6, 50e-6]
    adapt = [0.1, 0.05, 0.01] if quick else [0.3, 0.1, 0.05, 0.02, 0.01, 0.005, 0.002]
    fixed = [0.01] if quick else [0.1, 0.03, 0.01, 0.003, 0.001]      # dt / t_ref
    hend_r = 1e-3
    for radius in radii:
        case = f"2 wall approach R={um(radius)}"
        tau = tau0(radius)
        tref = wall_tref(radius, radius, hend_r * radius)
        # explicit: the velocity relaxes on tau0/(1 + R/h); at the target gap that is
        # ~tau0*h/R, which an explicit step must resolve (and stay below twice for stability)
        tau_loc = tau / (1.0 + 1.0 / hend_r)
        for c in (1.0, 0.3, 0.1):
            dt = c * tau_loc
            n = tref / dt
            row = Row(case, 2, "explicit", "dt/tau0", dt / tau, steps=n, status="not run",
                      series=f"explicit R={um(radius)}", role="estimate",
                      note=f"not run: would need {fmt_steps(n)} steps (dt = {c:g} x the "
                           f"relaxation time tau0/(1+R/h) = {tau_loc:.3g} s at h = 1e-3 R)")
            if n <= MAX_EXPLICIT_STEPS:       # never at the paper's scales; kept for variants
                row = run_case2(out, row, radius, {"scheme": "explicit", "dt_tau0": dt / tau,
                                                   "maxsteps": int(2 * n) + 10}, tref, hend_r)
            rows.append(row)
        for p in fixed:
            row = Row(case, 2, "fixed", "dt/tau0", p * tref / tau, series=f"fixed R={um(radius)}")
            rows.append(run_case2(out, row, radius, {"scheme": "fixed", "dt_tref": p,
                                                     "maxsteps": int(2.0 / p) + 10}, tref, hend_r))
            rows[-1].note = f"dt = {p:g} t_ref; " + rows[-1].note
            log(rows[-1])
        for p in adapt:
            row = Row(case, 2, "adapt", "xfrac", p, series=f"adapt R={um(radius)}")
            rows.append(run_case2(out, row, radius, {"scheme": "adapt", "xfrac": p,
                                                     "maxsteps": 10_000_000}, tref, hend_r))
            log(rows[-1])
    return rows


def run_case2(out: Path, row: Row, radius: float, variables: dict, tref: float,
              hend_r: float) -> Row:
    tag = f"R{um(radius)}_{row.scheme}_{row.parameter:.6g}"
    variables = dict(variables, R=radius, hend_R=hend_r, logfile="deposition.log")
    res = run_lmp("in.wall_approach", out / "work" / "case2" / tag, variables)
    row.wall_s = res.wall_s
    if not res.ok:
        row.status, row.note = res.failure()
        return row
    row.loop_time_s, row.steps = loop(res)
    if row.scheme == "explicit":
        th = res.thermo()
        t = crossing_time(th["Time"], th["v_gap"], hend_r * radius)
    else:
        dep = read_deposition_log_if_present(res.workdir / "deposition.log")
        t = dep.by_id().get(1, math.nan) if dep else math.nan
    row.status = "ok"
    row.error = abs(t - tref) / tref
    row.note = f"t = {t:.10g} s, t_ref = {tref:.10g} s"
    return row


# --- case 3: head-on approach to a fixed particle ----------------------------------------------
def headon_tref(radius: float, h0: float, h: float) -> float:
    """[(h0 - h) + (R/4) ln(h0/h)] / v_inf: drag + pair lubrication, through the core."""
    return float(core.headon_approach_time(SCENE, radius, h0, h))


def relaxation_time(radius: float, gap: float, vdw: bool) -> float:
    """Relaxation time of an explicit step at a gap to an equal fixed sphere, from the core's
    numbers: tau0 / (1 + xi4) (mass over drag + lubrication) and, with van der Waals, the vdW
    spring sqrt(m/k) = sqrt(tau0 / (v_inf |d xi3/dh|))."""
    tau = tau0(radius)
    xi = core.force_ratios(SCENE, radius, 0.0, gap * np.array([1.0, 1.001, 0.999]))
    t = tau / (1.0 + xi[0, 3])
    if vdw:
        stiffness = abs(xi[1, 2] - xi[2, 2]) / (0.002 * gap)        # d xi3 / dh
        t = min(t, math.sqrt(tau / (V_INF * stiffness)))
    return t


def case3(out: Path, quick: bool, log) -> list[Row]:
    rows: list[Row] = []
    radius = 5e-6
    tau = tau0(radius)
    hend_r = 1e-2
    tref = headon_tref(radius, radius, hend_r * radius)     # lubrication only, overdamped
    adapt = [0.2, 0.05] if quick else [0.2, 0.1, 0.05, 0.02, 0.01]
    fixed = [0.03] if quick else [0.1, 0.03, 0.01, 0.003]     # dt / t_ref
    for vdw in (0, 1):
        case = "3a head-on, lubrication" if vdw == 0 else "3b head-on, + vdW capture"
        hend = hend_r * radius if vdw == 0 else HCAP * HMIN
        # explicit: the relaxation time of the velocity at the target gap
        tau_loc = relaxation_time(radius, hend, bool(vdw))
        for c in (1.0, 0.3, 0.1):
            dt = c * tau_loc
            n = tref / dt
            rows.append(Row(case, 3, "explicit", "dt/tau0", dt / tau, steps=n, status="not run",
                            series=f"explicit {case[:2]}", role="estimate",
                            note=f"not run: would need {fmt_steps(n)} steps (dt = {c:g} x the "
                                 f"relaxation time {tau_loc:.3g} s at the target gap)"))
        ref_times = {}
        for scheme, pname, ladder in (("fixed", "dt/tref", fixed), ("adapt", "xfrac", adapt)):
            ref_p = ladder[-1] / 8.0
            results = []
            for p in ladder + [ref_p]:
                variables = {"scheme": scheme, "vdw": vdw, "R": radius, "hend_R": hend_r,
                             "hmin": HMIN, "hcap_hmin": HCAP}
                if scheme == "fixed":
                    variables.update(dt_tref=p, maxsteps=int(3.0 / p) + 10)
                else:
                    variables.update(xfrac=p, maxsteps=2_000_000)
                res = run_lmp("in.headon", out / "work" / "case3" / f"vdw{vdw}_{scheme}_{p:g}",
                              variables)
                results.append((p, res))
            ref_t = math.nan
            p, res = results[-1]
            if res.ok:
                th = res.thermo()
                ref_t = crossing_time(th["Time"], th["v_gap"], hend)
            for p, res in results:
                is_ref = p == ref_p
                param = p * tref / tau if scheme == "fixed" else p
                row = Row(case, 3, scheme, "dt/tau0" if scheme == "fixed" else "xfrac", param,
                          series=f"{scheme} {case[:2]}", wall_s=res.wall_s)
                if not res.ok:
                    row.status, row.note = res.failure()
                    rows.append(row)
                    continue
                row.loop_time_s, row.steps = loop(res)
                th = res.thermo()
                t = crossing_time(th["Time"], th["v_gap"], hend)
                what = f"dt = {p:g} t_lub" if scheme == "fixed" else f"xfrac = {p:g}"
                if math.isnan(t):
                    row.status = "incomplete"
                    row.note = (f"{what}: the gap did not reach {hend:.3g} m within "
                                f"{row.steps:.0f} steps (last gap {th['v_gap'][-1]:.3g} m)")
                    if scheme == "fixed":
                        row.note += ("; the step is far above the relaxation time of the "
                                     "explicit vdW force, the midpoint resistance is taken past "
                                     "contact and the particle crawls")
                elif is_ref:
                    row.status, row.role = "reference", "reference"
                    ref_times[scheme] = (t, row)
                    row.note = f"reference ({what}): t = {t:.10g} s"
                    if vdw == 0:
                        row.note += (f"; overdamped formula [(h0-h) + (R/4) ln(h0/h)]/v_inf = "
                                     f"{tref:.10g} s (rel. diff {abs(t - tref) / tref:.1e})")
                else:
                    row.error = abs(t - ref_t) / ref_t
                    row.note = f"{what}: t = {t:.10g} s vs reference {ref_t:.10g} s"
                rows.append(row)
                log(row)
        if len(ref_times) == 2:       # the two schemes' references against each other
            (t_fix, row_fix), (t_ad, _) = ref_times["fixed"], ref_times["adapt"]
            row_fix.note += (f"; vs the adapt reference {t_ad:.10g} s: rel. diff "
                             f"{abs(t_fix - t_ad) / t_ad:.1e}")
    return rows
