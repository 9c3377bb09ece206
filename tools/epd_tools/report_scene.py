"""`epd report` case 4: the paper's EPD scene, deposition times against a 10x smaller xfrac."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .deplog import read_deposition_log_if_present
from .report_common import (HMIN, PAPER, V_INF, Row, describe_change, loop, relative_errors,
                            run_lmp, tau0, time_change)
from .runner import LmpRun, loop_line


# --- case 4: the paper's EPD scene -------------------------------------------------------------
def case4(out: Path, quick: bool, log) -> list[Row]:
    rows: list[Row] = []
    default = 0.05 if quick else 0.01         # the deck's default is 0.01
    ladder = [default] if quick else [0.05, 0.02, default]
    ref_p = default / 10.0
    walltime = 15 if quick else 120           # per run (LAMMPS timer timeout), s
    variants = [("4 paper scene", {})]
    if not quick:
        variants += [("4 paper scene, seed 2", {"seed": 2}),
                     ("4 paper scene, seed 7", {"seed": 7}),
                     ("4 paper scene, deposit contact", {"deposit": "contact"}),
                     ("4 paper scene, A_H = 0 (diagnostic)", {"AH": 0.0})]
    for case, extra in variants:
        # explicit: dt resolving tau0*hmin/(2R) of the smallest particle (as inputs/in.demo)
        dt_exp = 0.5 * tau0(1e-6) * HMIN / 1e-6
        results: dict[float, tuple[LmpRun, dict]] = {}
        order = [default, ref_p] + [p for p in ladder if p != default]
        for p in order:
            done = finished(results.get(default))
            if p != default and p != ref_p and not done:
                continue        # the default did not finish: the rest of the ladder is moot
            limit = walltime
            if p == ref_p and done:
                # the reference takes ~10x the steps of the default: give it the time
                cap = 35.0 if quick else 480.0
                limit = max(walltime, min(cap, 15.0 * results[default][0].wall_s))
            tag = "".join(f"{k}{v}_" for k, v in extra.items()) + f"xfrac_{p:g}"
            res = run_lmp("in.paper_epd", out / "work" / "case4" / tag,
                          dict(extra, xfrac=p, walltime=f"{limit:.0f}", nthermo=100,
                               deplog="deposition.log", dumpfile="dump.paper_epd"),
                          timeout=limit + 120)
            results[p] = (res, deposition_times(res))
        if not extra:
            base = results[default]
        ref = results[ref_p][1]
        t_dep = max(ref.values()) if ref else math.nan
        if finished(results.get(ref_p)):
            n_exp = t_dep / dt_exp
            basis = f"the deposition time {t_dep:.3g} s"
        else:
            t_est = 1e-3 / V_INF
            n_exp = t_est / dt_exp
            basis = f"L/v_inf = {t_est:.3g} s"
        rows.append(Row(case, 4, "explicit", "dt/tau0", dt_exp / tau0(1e-6), steps=n_exp,
                        status="not run", series="explicit", role="estimate",
                        note=f"not run: would need ~{n_exp:.1g} steps (dt = tau0(1um)*hmin/(2um)"
                             f" = {dt_exp:.2g} s over {basis}; HOST-NOTES: ~1e11 steps for one "
                             f"1-um particle to reach the electrode)"))
        for p in ladder + [ref_p]:
            if p not in results:
                continue
            res, dep = results[p]
            label = " ".join(f"{k}={v}" for k, v in extra.items())
            row = Row(case, 4, "adapt", "xfrac", p, series="adapt" + (f" {label}" if extra else ""),
                      wall_s=res.wall_s)
            if not res.ok:
                row.status, row.note = res.failure()
                if p == ref_p:
                    row.role = "reference"
                try:
                    th = res.thermo()
                    row.steps = th["Step"][-1]
                    row.note += (f" at step {th['Step'][-1]:.0f}, t = {th['Time'][-1]:.6g} s, "
                                 f"{len(dep)} deposited, wall {res.wall_s:.1f} s (see "
                                 f"{res.log})")
                except Exception:            # no thermo at all: the note says enough
                    pass
                rows.append(row)
                log(row)
                continue
            row.loop_time_s, row.steps = loop(res)
            status = scene_status(res, dep)
            if p == ref_p:
                row.role = "reference"
                row.status = "reference" if finished(results[p]) else "incomplete"
                row.note = f"reference (xfrac = {p:g}): {status}"
            else:
                common, err = relative_errors(dep, ref)
                if common:
                    row.error = float(err.max())
                    worst = common[int(np.argmax(err))]
                    touched = deposition_times(res, "touched")
                    touched_ref = deposition_times(results[ref_p][0], "touched")
                    moved = sum(touched[i] != touched_ref[i] for i in common)
                    row.note = (f"{status}; largest error at id {worst} ({dep[worst]:.6g} s vs "
                                f"{ref[worst]:.6g} s), over {len(common)} particles deposited in "
                                f"both runs; median error {np.median(err):.1e}, "
                                f"{int((err > 1e-2).sum())} particles above 1e-2, {moved} landed "
                                f"on a different neighbour/electrode than in the reference")
                else:
                    row.note = status
                if not (finished(results[p]) and finished(results[ref_p])):
                    row.status = "incomplete"
            rows.append(row)
            log(row)
    rows.append(accurate_resistances(out, base, default, walltime, log))
    return rows


def accurate_resistances(out: Path, base: tuple[LmpRun, dict], p: float, walltime: float,
                         log) -> Row:
    """The paper scene at the default xfrac with `resistance accurate` (Jeffrey & Onishi pair,
    Brenner electrode): its `error` column is the largest relative change of a deposition time
    against the paper's Eqs 17, 19 at the same xfrac (a change of the model, not an error)."""
    limit = max(walltime, 3.0 * base[0].wall_s)
    res = run_lmp("in.paper_epd", out / "work" / "case4" / f"resistance_accurate_xfrac_{p:g}",
                  dict(xfrac=p, resistance="accurate", walltime=f"{limit:.0f}", nthermo=100,
                       deplog="deposition.log", dumpfile="dump.paper_epd"), timeout=limit + 120)
    row = Row("4 paper scene, accurate resistances", 4, "adapt", "xfrac", p,
              series="adapt resistance=accurate", wall_s=res.wall_s, role="comparison")
    if not res.ok:
        row.status, row.note = res.failure()
    else:
        row.loop_time_s, row.steps = loop(res)
        dep = deposition_times(res)
        change = time_change(base[1], dep)
        row.error = abs(change["largest"])
        row.note = (scene_status(res, dep) + "; " +
                    describe_change(change, "against the paper's resistances at this xfrac") +
                    " (the error column is that largest |change|)")
        if not (finished((res, dep)) and finished(base)):
            row.status = "incomplete"
    log(row)
    return row


def deposition_times(res, column: str = "time") -> dict[int, float]:
    """atom id -> deposition time (or touched) of a run's deposition log; {} without one."""
    dep = read_deposition_log_if_present(res.workdir / "deposition.log")
    return dep.by_id(column) if dep else {}


def finished(item) -> bool:
    if item is None:
        return False
    res, dep = item
    return res.ok and len(dep) >= scene_natoms(res)


def scene_natoms(res: LmpRun) -> int:
    found = loop_line(res.log.read_text()) if res.log.is_file() else None
    return found[3] if found else PAPER["natoms"]


def scene_status(res: LmpRun, dep: dict) -> str:
    """Deposited count, wall time, and where the time went (dt trace, solver iterations)."""
    n = scene_natoms(res)
    th = res.thermo()
    text = f"{len(dep)}/{n} deposited, wall {res.wall_s:.1f} s"
    if th and len(th.get("Step", [])) > 1:
        t_end = th["Time"][-1]
        text += f", simulated time {t_end:.6g} s"
        if len(dep) < n:
            tail = slice(int(0.9 * len(th["Step"])), None)
            dts = th["f_integ[1]"][tail]
            cg = th["f_integ[2]"][tail]
            text += (f"; NOT FINISHED (wall-time limit): over the last 10% of thermo rows "
                     f"dt (f_integ[1]) median {np.median(dts):.2g} s, min {np.min(dts):.2g} s, "
                     f"MINRES iterations (f_integ[2]) median {np.median(cg):.0f}, "
                     f"lubricated free pairs (f_integ[4]) {th['f_integ[4]'][-1]:.0f}")
            if "f_integ[6]" in th:
                kinds = {0: "dtmax", 1: "neighbour skin", 2: "electrode gap", 3: "pair gap or capture",
                         4: "stiffness", 5: "held pair turning", 6: "Brownian diffusion",
                         7: "growing back after a retaken step", 8: "drift of the held gaps"}
                kind = th["f_integ[6]"][tail].astype(int)
                who = th["f_integ[5]"][tail].astype(int)
                k_mode = int(np.bincount(kind).argmax())
                ids, counts = np.unique(who[kind == k_mode], return_counts=True)
                top = ", ".join(f"{i}" for i in ids[np.argsort(-counts)][:3])
                text += (f", step limited by the {kinds.get(k_mode, k_mode)} bound "
                         f"(f_integ[6] = {k_mode}) of atoms {top} (f_integ[5])")
            big = np.nonzero(th["Dt"] < 1e-3 * np.median(th["Dt"][: max(2, len(th["Dt"]) // 10)]))[0]
            if len(big):
                k = big[0]
                text += (f"; dt first fell 1000x below its early median at step "
                         f"{th['Step'][k]:.0f} (t = {th['Time'][k]:.6g} s)")
    return text
