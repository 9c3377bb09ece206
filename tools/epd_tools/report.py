"""`epd report`: error against run time of the integration schemes on fixed reference cases.

Schemes
  explicit   fix nve/sphere + fix epd/field (the paper's explicit DEM scheme), fixed dt
  fixed      fix epd/integrate at a fixed step
  adapt      fix epd/integrate adapt xfrac (several xfrac)

Reference cases (numbers as in the issue)
  1  free speed-up, R = 1, 5, 50 um (inputs/in.speedup): error = max over the thermo rows of
     |v - v_Eq24| / v_inf up to t = 10 tau0 (Eq 24 of the paper).
  2  overdamped approach to the electrode with wall lubrication, R = 1, 50 um, h = R -> 1e-3 R
     (inputs/in.wall_approach): error = |t - t_ref| / t_ref with t the time at which the gap
     reaches the target and t_ref = [(h0 - h) + R ln(h0/h)] / v_inf.
  3  head-on approach to a fixed particle, R = 5 um (inputs/in.headon): (a) pair lubrication
     only, h = R -> 1e-2 R; (b) with van der Waals capture to the gap floor (1.001 hmin).  Reference:
     the same scheme at an 8x smaller xfrac / dt than the finest of its ladder.
  4  the paper's EPD scene (inputs/in.paper_epd): error = largest relative error of the
     per-particle deposition times against a run at a 10x smaller xfrac.

Every run is a LAMMPS deck from inputs/ driven with -var overrides in DIR/work/...; the loop
time is LAMMPS's "Loop time".  Outputs: DIR/report.csv, DIR/report.md, DIR/work_precision.png.
The explicit scheme is run only where it needs at most MAX_EXPLICIT_STEPS steps; elsewhere
the table says how many it would need (estimated from its stability/accuracy time scale).
"""

from __future__ import annotations

import csv
import dataclasses
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from . import core

REPO = Path(__file__).resolve().parents[2]
INPUTS = REPO / "inputs"
BIN = Path(sys.executable).parent

# --- the paper's parameters (section 3.1; they are also the decks' defaults) ------------------
MU = 1e-3
EPS_R = 78.0
ZETA = -1e-3
E_FIELD = 100.0
RHO_P = 2500.0
RHO_F = 1000.0
A_H = 5e-20
HMIN = 4e-10
HCAP = 1.001                   # case 3b target gap / hmin (capture)
SCENE = core.Scene(efield=E_FIELD, zeta=abs(ZETA), viscosity=MU, rel_permittivity=EPS_R,
                   particle_density=RHO_P, fluid_density=RHO_F, hamaker=A_H)
V_INF = core.smoluchowski_speed(SCENE)            # Eq 3, from the C++ core

MAX_EXPLICIT_STEPS = 2_000_000
ERROR_FLOOR = 1e-17            # exact (0) errors are plotted here
BENCH_CASE1_ERROR = 1e-6
BENCH_CASE2_ERROR = 1e-3
BENCH_CASE2_STEPS = 1000
BENCH_CASE4_WALL = 60.0
BENCH_CASE1_RATIO = 100.0


def tau0(radius: float) -> float:
    """Eq 25 with the added mass (rho = rho_p + rho_f / 2), from the C++ core."""
    return float(core.speed_up_time(SCENE, radius))


def mass_eff(radius: float) -> float:
    return (RHO_P + 0.5 * RHO_F) * 4.0 / 3.0 * math.pi * radius**3


def um(radius: float) -> str:
    return f"{radius * 1e6:g}um"


# --- one row of the report ---------------------------------------------------------------------
@dataclasses.dataclass
class Row:
    case: str              # e.g. "1 speed-up R=5um"
    panel: int             # 1..4 (plot panel)
    scheme: str            # explicit | fixed | adapt
    param_name: str        # dt/tau0 | xfrac
    parameter: float
    steps: float = math.nan
    loop_time_s: float = math.nan
    error: float = math.nan
    status: str = "ok"     # ok | reference | not run | failed | incomplete
    note: str = ""
    wall_s: float = math.nan
    series: str = ""       # plot line label
    role: str = "ladder"   # ladder | reference | estimate

    def csv_row(self) -> list:
        def num(v, fmt="{:.6g}"):
            return "" if v is None or (isinstance(v, float) and math.isnan(v)) else fmt.format(v)
        return [self.case, self.scheme, num(self.parameter), num(self.steps, "{:.0f}"),
                num(self.loop_time_s), num(self.error, "{:.3e}"), self.param_name, self.status,
                self.note]


CSV_HEADER = ["case", "scheme", "parameter", "steps", "loop_time_s", "error", "parameter_name",
              "status", "note"]


# --- running LAMMPS ----------------------------------------------------------------------------
@dataclasses.dataclass
class LmpRun:
    rc: int
    workdir: Path
    log: Path
    wall_s: float
    output: str
    best_loop: float = math.nan     # smallest loop time over repeats (see run_lmp)

    @property
    def ok(self) -> bool:
        return self.rc == 0

    def error_line(self) -> str:
        log = self.log.read_text(errors="replace") if self.log.is_file() else ""
        for text in (self.output, log):
            for line in text.splitlines()[::-1]:
                if "ERROR" in line:
                    return line.strip()
        return f"exit code {self.rc}"

    def failure(self) -> tuple[str, str]:
        """(status, note) of a failed run: `diverged` when the scheme lost the particles
        (an unstable step), `failed` otherwise (a broken deck or plugin)."""
        line = self.error_line()
        if "Lost atoms" in line or "Out of range atoms" in line or "nan" in line.lower():
            return "diverged", "diverged: " + line
        return "failed", line

    def loop(self) -> tuple[float, float]:
        """(loop time in s, steps) of the last run in the log."""
        text = self.log.read_text() if self.log.is_file() else ""
        found = re.findall(r"^Loop time of (\S+) on \d+ procs for (\d+) steps", text, re.M)
        if not found:
            return math.nan, math.nan
        loop = float(found[-1][0])
        return (loop if math.isnan(self.best_loop) else min(loop, self.best_loop)), \
            float(found[-1][1])

    def thermo(self) -> dict[str, np.ndarray]:
        """Thermo columns of the last run (lammps.formats.LogFile; for a run that ended with an
        error, whose thermo block LogFile does not return, the rows after the last header)."""
        from lammps.formats import LogFile
        if not self.log.is_file():
            return {}
        runs = LogFile(str(self.log)).runs if self.ok else []
        if runs:
            return {k: np.asarray(v, dtype=float) for k, v in runs[-1].items()}
        header, data = None, []
        for line in self.log.read_text(errors="replace").splitlines():
            words = line.split()
            if words[:1] == ["Step"]:
                header, data = words, []
            elif header and len(words) == len(header):
                try:
                    data.append([float(w) for w in words])
                except ValueError:
                    pass
        if not header or not data:
            return {}
        cols = np.array(data).T
        return {k: cols[n] for n, k in enumerate(header)}


REPEATS = 1                  # set by run_report: full mode repeats short runs


def run_lmp(deck: str, workdir: Path, variables: dict, timeout: float = 300.0) -> LmpRun:
    """Runs inputs/DECK in workdir with -var overrides.  Runs are deterministic, so a run whose
    loop time is below 0.05 s (timer noise on a shared machine) is repeated up to REPEATS times
    and the smallest loop time is kept; the files are those of the last repeat."""
    res = run_lmp_once(deck, workdir, variables, timeout)
    best = res.loop()[0] if res.ok else math.nan
    for _ in range(REPEATS - 1):
        if not (res.ok and best < 0.05):
            break
        again = run_lmp_once(deck, workdir, variables, timeout)
        if not again.ok:
            break
        best = min(best, again.loop()[0])
        res = again
    res.best_loop = best
    return res


def run_lmp_once(deck: str, workdir: Path, variables: dict, timeout: float) -> LmpRun:
    workdir.mkdir(parents=True, exist_ok=True)
    # LAMMPS reads its input as it goes: run a snapshot, so that an edit of inputs/ during a
    # long run cannot change (or break) the rest of it
    shutil.copyfile(INPUTS / deck, workdir / deck)
    cmd = [str(BIN / "lmp"), "-in", deck, "-log", "log.lammps", "-screen", "none", "-nocite"]
    for key, value in variables.items():
        cmd += ["-var", key, value if isinstance(value, str) else f"{value:.17g}"]
    (workdir / "command.txt").write_text(" ".join(cmd) + "\n")
    env = dict(os.environ, OMP_NUM_THREADS="1")
    start = time.perf_counter()
    # own process group, so that a run past its timeout is stopped with all its children
    proc = subprocess.Popen(cmd, cwd=workdir, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, env=env, stdin=subprocess.DEVNULL, start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=timeout)
        rc = proc.returncode
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        rc, out = -9, f"ERROR: killed after {timeout:.0f} s (subprocess timeout)"
    wall = time.perf_counter() - start
    return LmpRun(rc, workdir, workdir / "log.lammps", wall, out)


def read_deposition_log(path: Path, column: int = 0) -> dict[int, float]:
    """id -> deposition time (column 0) or another column (6: touched) of a fix epd/integrate
    deposition log ("time id radius x y z touched")."""
    values: dict[int, float] = {}
    if not path.is_file():
        return values
    for line in path.read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        parts = line.split()
        values.setdefault(int(parts[1]), float(parts[column]))
    return values


def crossing_time(t: np.ndarray, gap: np.ndarray, target: float) -> float:
    """Time at which the gap first reaches `target`, linear between the two bracketing rows."""
    below = np.nonzero(gap <= target)[0]
    if len(below) == 0 or below[0] == 0:
        return math.nan
    k = below[0]
    g0, g1, t0, t1 = gap[k - 1], gap[k], t[k - 1], t[k]
    return t0 + (g0 - target) / (g0 - g1) * (t1 - t0)


def fmt_steps(n: float) -> str:
    return f"{n:.2g}" if n >= 1e6 else f"{n:.0f}"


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
    row.loop_time_s, row.steps = res.loop()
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
    return ((h0 - h) + radius * math.log(h0 / h)) / V_INF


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
    row.loop_time_s, row.steps = res.loop()
    if row.scheme == "explicit":
        th = res.thermo()
        t = crossing_time(th["Time"], th["v_gap"], hend_r * radius)
    else:
        dep = read_deposition_log(res.workdir / "deposition.log")
        t = dep.get(1, math.nan)
    row.status = "ok"
    row.error = abs(t - tref) / tref
    row.note = f"t = {t:.10g} s, t_ref = {tref:.10g} s"
    return row


# --- case 3: head-on approach to a fixed particle ----------------------------------------------
def headon_tref(radius: float, h0: float, h: float) -> float:
    return ((h0 - h) + 0.25 * radius * math.log(h0 / h)) / V_INF


def case3(out: Path, quick: bool, log) -> list[Row]:
    rows: list[Row] = []
    radius = 5e-6
    tau = tau0(radius)
    hend_r = 1e-2
    tref = headon_tref(radius, radius, hend_r * radius)     # lubrication only, overdamped
    adapt = [0.2, 0.05] if quick else [0.2, 0.1, 0.05, 0.02, 0.01]
    fixed = [0.03] if quick else [0.1, 0.03, 0.01, 0.003]     # dt / t_ref
    m = mass_eff(radius)
    for vdw in (0, 1):
        case = "3a head-on, lubrication" if vdw == 0 else "3b head-on, + vdW capture"
        hend = hend_r * radius if vdw == 0 else HCAP * HMIN
        # explicit: the relaxation time of the velocity at the target gap, m / resistance,
        # and with vdW also the vdW spring sqrt(m/k), k = A R/(6 h^3) (equal spheres, h << R)
        tau_loc = m / (6.0 * math.pi * MU * radius * (1.0 + radius / (4.0 * hend)))
        if vdw:
            tau_loc = min(tau_loc, math.sqrt(m / (A_H * radius / (6.0 * hend**3))))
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
                row.loop_time_s, row.steps = res.loop()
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
            results[p] = (res, read_deposition_log(res.workdir / "deposition.log"))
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
            row.loop_time_s, row.steps = res.loop()
            status = scene_status(res, dep)
            if p == ref_p:
                row.role = "reference"
                row.status = "reference" if finished(results[p]) else "incomplete"
                row.note = f"reference (xfrac = {p:g}): {status}"
            else:
                common = sorted(set(dep) & set(ref))
                if common:
                    err = np.array([abs(dep[i] - ref[i]) / ref[i] for i in common])
                    row.error = float(err.max())
                    worst = common[int(np.argmax(err))]
                    touched = read_deposition_log(res.workdir / "deposition.log", column=6)
                    touched_ref = read_deposition_log(results[ref_p][0].workdir
                                                      / "deposition.log", column=6)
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
    return rows


def finished(item) -> bool:
    if item is None:
        return False
    res, dep = item
    return res.ok and len(dep) >= scene_natoms(res)


def scene_natoms(res: LmpRun) -> int:
    text = res.log.read_text() if res.log.is_file() else ""
    found = re.findall(r"for \d+ steps with (\d+) atoms", text)
    return int(found[-1]) if found else 100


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
                kinds = {1: "neighbour skin", 2: "electrode gap", 3: "pair gap or capture",
                         4: "stiffness", 5: "held pair turning"}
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


# --- outputs -----------------------------------------------------------------------------------
def steps_at_error(rows: list[Row], target: float) -> tuple[float, str]:
    """Steps needed for `target` by log-log interpolation of (steps, error) of one series."""
    pts = sorted((r.steps, max(r.error, ERROR_FLOOR)) for r in rows
                 if r.status == "ok" and not math.isnan(r.error))
    if not pts:
        return math.nan, "no data"
    for (n0, e0), (n1, e1) in zip(pts, pts[1:]):
        if e0 >= target >= e1:
            s = (math.log(target) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return math.exp(math.log(n0) + s * (math.log(n1) - math.log(n0))), "interpolated"
    if pts[-1][1] > target and len(pts) >= 2:      # extrapolate from the two finest runs
        (n0, e0), (n1, e1) = pts[-2], pts[-1]
        slope = (math.log(e1) - math.log(e0)) / (math.log(n1) - math.log(n0))
        if slope < 0:
            return math.exp(math.log(n1) + (math.log(target) - math.log(e1)) / slope), \
                "extrapolated"
    if pts[0][1] <= target:
        return pts[0][0], "already at the coarsest run"
    return math.nan, "not reached"


def benchmarks(rows: list[Row]) -> list[str]:
    lines = []
    # case 1: at equal error 1e-6, explicit steps / epd/integrate steps >= 100
    c1 = sorted({r.case for r in rows if r.panel == 1},
                key=lambda c: float(c.split("R=")[1].rstrip("um")))
    if c1:
        worst = math.inf
        parts = []
        for case in c1:
            exp_rows = [r for r in rows if r.case == case and r.scheme == "explicit"]
            n_exp, how = steps_at_error(exp_rows, BENCH_CASE1_ERROR)
            epd = [r.steps for r in rows if r.case == case and r.scheme in ("fixed", "adapt")
                   and r.status == "ok" and r.error <= BENCH_CASE1_ERROR]
            n_epd = min(epd) if epd else math.nan
            ratio = n_exp / n_epd
            worst = min(worst, ratio) if not math.isnan(ratio) else worst
            parts.append(f"{case.split()[-1]}: nve/sphere {fmt_steps(n_exp)} steps ({how}) vs "
                         f"epd/integrate {fmt_steps(n_epd)} steps, {ratio:.3g}x")
        ok = worst >= BENCH_CASE1_RATIO and not math.isinf(worst)
        lines.append(f"- **{'PASS' if ok else 'FAIL'}** case 1 at equal error "
                     f"{BENCH_CASE1_ERROR:g} (max |v - v_Eq24|/v_inf over 10 tau0): at least "
                     f"{BENCH_CASE1_RATIO:g}x fewer steps than nve/sphere. " + "; ".join(parts))
    # case 2: R = 50 um to 1e-3 in at most 1000 steps
    c2 = [r for r in rows if r.case == "2 wall approach R=50um" and r.scheme in ("adapt", "fixed")
          and r.status == "ok" and r.error <= BENCH_CASE2_ERROR]
    if any(r.case == "2 wall approach R=50um" for r in rows):
        if c2:
            best = {}
            for r in c2:
                if r.scheme not in best or r.steps < best[r.scheme].steps:
                    best[r.scheme] = r
            ok = min(r.steps for r in best.values()) <= BENCH_CASE2_STEPS
            what = "; ".join(f"{r.scheme} {r.param_name} {r.parameter:.3g}: {r.steps:.0f} steps, "
                             f"error {r.error:.2e}, loop time {r.loop_time_s:.2g} s"
                             for r in best.values())
            lines.append(f"- **{'PASS' if ok else 'FAIL'}** case 2 (R = 50 um, h = R -> 1e-3 R) "
                         f"to relative error <= {BENCH_CASE2_ERROR:g} in at most "
                         f"{BENCH_CASE2_STEPS} steps (fewest steps per scheme): {what}")
        else:
            lines.append(f"- **FAIL** case 2 (R = 50 um): no run reached {BENCH_CASE2_ERROR:g}")
    # case 4: full deposition in under 60 s of wall time
    c4 = [r for r in rows if r.case == "4 paper scene" and r.scheme == "adapt"
          and r.role == "ladder"]
    ref4 = [r for r in rows if r.case == "4 paper scene" and r.role == "reference"]
    if c4:
        r = min(c4, key=lambda r: abs(r.parameter - 0.05))
        done = r.status in ("ok", "incomplete") and "NOT FINISHED" not in r.note
        ok = done and r.wall_s < BENCH_CASE4_WALL
        lines.append(f"- **{'PASS' if ok else 'FAIL'}** case 4 (paper scene, 100 particles) to "
                     f"full deposition in under {BENCH_CASE4_WALL:g} s wall time on one core: "
                     f"xfrac {r.parameter:g}: {r.steps:.0f} steps, loop time "
                     f"{r.loop_time_s:.3g} s, wall {r.wall_s:.3g} s, "
                     + ("full deposition" if done else
                        "did not finish (" + (r.note.split(';')[0] if r.status != "ok" and
                                              r.status != "incomplete" else
                                              r.note.split(';')[0]) + ")") +
                     (f", error vs xfrac {ref4[0].parameter:g}: {r.error:.2e}"
                      if not math.isnan(r.error) else ""))
    return lines


def write_csv(rows: list[Row], path: Path) -> None:
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_HEADER)
        for r in rows:
            w.writerow(r.csv_row())


def write_markdown(rows: list[Row], path: Path, bench: list[str], meta: str) -> None:
    def num(v, f):
        return "" if math.isnan(v) else f.format(v)
    lines = ["# Error against run time: explicit nve/sphere vs fix epd/integrate", "", meta, "",
             "## Benchmarks", "", *bench, "",
             "## Runs", "",
             "| case | scheme | parameter | steps | loop time (s) | error | note |",
             "|---|---|---|---:|---:|---:|---|"]
    for r in rows:
        steps = "" if math.isnan(r.steps) else (fmt_steps(r.steps) if r.status == "not run"
                                                else f"{r.steps:.0f}")
        err = num(r.error, "{:.2e}")
        if r.status == "reference":
            err = "(reference)"
        lines.append(f"| {r.case} | {r.scheme} | {r.param_name} = {r.parameter:.3g} | {steps} | "
                     f"{num(r.loop_time_s, '{:.3g}')} | {err} | {r.note.replace('|', chr(92) + '|')} |")
    if REPEATS > 1:
        lines += ["", f"Loop times below 0.05 s are the smallest of up to {REPEATS} identical "
                  "runs (timer noise on a shared machine)."]
    lines += ["", "Errors: case 1 max |v - v_Eq24|/v_inf over the run (10 tau0); case 2 |t - t_ref|"
              "/t_ref with t_ref = [(h0 - h) + R ln(h0/h)]/v_inf; case 3 |t - t_ref|/t_ref against "
              "the same scheme at 8x smaller dt/xfrac (the `reference` rows); case 4 max over "
              "particles of |t_i - t_i,ref|/t_i,ref against xfrac 10x smaller. Loop time = LAMMPS "
              "`Loop time` (one core). Error 0 (exact to round-off) is plotted at "
              f"{ERROR_FLOOR:g}.", ""]
    path.write_text("\n".join(lines))


def plot(rows: list[Row], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    titles = {1: "1: free speed-up (Eq 24)", 2: "2: approach to the electrode",
              3: "3: head-on approach (a: lubrication, b: + vdW)", 4: "4: paper EPD scene"}
    fig, axes = plt.subplots(2, 2, figsize=(12, 9))
    styles = {"explicit": "o-", "fixed": "s-", "adapt": "^-"}
    for panel, ax in zip((1, 2, 3, 4), axes.flat):
        sel = [r for r in rows if r.panel == panel]
        series: dict[str, list[Row]] = {}
        for r in sel:
            if r.status in ("ok", "incomplete") and not math.isnan(r.error) \
                    and not math.isnan(r.loop_time_s):
                series.setdefault(r.series, []).append(r)
        for name, pts in series.items():
            pts = sorted(pts, key=lambda r: r.steps)
            ax.loglog([r.loop_time_s for r in pts], [max(r.error, ERROR_FLOOR) for r in pts],
                      styles.get(pts[0].scheme, "x-"), label=name, ms=5)
        notrun = [r for r in sel if r.status == "not run"]
        if notrun:
            smallest = min(r.steps for r in notrun)
            ax.text(0.02, 0.02, f"explicit: not run (needs >= {smallest:.1g} steps)",
                    transform=ax.transAxes, fontsize=8)
        if not sel:
            ax.text(0.5, 0.5, "case not run", transform=ax.transAxes, ha="center")
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_title(titles[panel], fontsize=10)
        ax.set_xlabel("LAMMPS loop time (s)")
        ax.set_ylabel("error")
        ax.grid(True, which="both", alpha=0.3)
        if series:
            ax.legend(fontsize=7)
    fig.suptitle("Work-precision: nve/sphere + epd/field vs fix epd/integrate (fixed, adapt)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# --- the command -------------------------------------------------------------------------------
def snapshot_plugin(out: Path) -> Path:
    """Copies the plugin build into DIR/plugin and points every run at the copy
    (EPD_PLUGIN_DIR, read by epd_tools.plugin.plugin_dir), so that a rebuild of build/ while
    the report runs cannot mix two builds in one report.  Returns the build copied."""
    from . import plugin

    source = Path(plugin.plugin_dir()) / "epdplugin.so"
    if not source.is_file():
        raise SystemExit(f"epd report: no plugin at {source}: run tools/setup.sh")
    target = out.resolve() / "plugin"
    target.mkdir(parents=True, exist_ok=True)
    shutil.copy2(source, target / "epdplugin.so")
    os.environ["EPD_PLUGIN_DIR"] = str(target)
    return source


def plugin_identity(so: Path) -> str:
    """Which plugin build the numbers come from (the styles are under active development)."""
    import hashlib

    if not so.is_file():
        return f"Plugin {so}: missing."
    digest = hashlib.sha256(so.read_bytes()).hexdigest()[:12]
    stamp = time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime(so.stat().st_mtime))
    so_name = f"{so.parent.name}/{so.name}"
    try:
        head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "src-plugin"],
                               capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        head, dirty = "?", ""
    return (f"Plugin {so_name} sha256 {digest}, built {stamp} UTC, source at git {head}"
            f"{' + uncommitted changes in src-plugin/' if dirty else ''}.")


def run_report(out: Path, quick: bool, cases: list[int]) -> int:
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    source = snapshot_plugin(out)
    plugin_used = plugin_identity(out.resolve() / "plugin" / "epdplugin.so")
    global REPEATS
    REPEATS = 1 if quick else 3

    def log(row: Row) -> None:
        err = "" if math.isnan(row.error) else f" error {row.error:.2e}"
        loop = "" if math.isnan(row.loop_time_s) else f" loop {row.loop_time_s:.3g} s"
        steps = "" if math.isnan(row.steps) else f" steps {row.steps:.0f}"
        print(f"  [{time.perf_counter() - start:6.1f} s] {row.case} | {row.scheme} "
              f"{row.param_name} {row.parameter:.3g} | {row.status}{steps}{loop}{err}",
              flush=True)

    rows: list[Row] = []
    funcs = {1: case1, 2: case2, 3: case3, 4: case4}
    timings = {}
    for c in cases:
        print(f"epd report: case {c} ({'quick' if quick else 'full'})", flush=True)
        t0 = time.perf_counter()
        rows += funcs[c](out, quick, log)
        timings[c] = time.perf_counter() - t0
    total = time.perf_counter() - start
    bench = benchmarks(rows)
    meta = (f"Generated by `epd report{' --quick' if quick else ''} --cases "
            f"{','.join(map(str, cases))}` in {total:.0f} s ("
            + ", ".join(f"case {c}: {t:.0f} s" for c, t in timings.items()) +
            f"); LAMMPS {BIN / 'lmp'}, one core, OMP_NUM_THREADS=1. "
            f"v_inf = {V_INF:.4g} m/s (E = {E_FIELD:g} V/m, zeta = {ZETA:g} V, eps_r = {EPS_R:g}, "
            f"mu = {MU:g} Pa s); rho_p = {RHO_P:g}, rho_f = {RHO_F:g} kg/m^3. "
            f"{plugin_used} Every run used this copy of {source} (taken at the start).")
    write_csv(rows, out / "report.csv")
    write_markdown(rows, out / "report.md", bench, meta)
    plot(rows, out / "work_precision.png")

    print()
    print(f"{'case':<36s} {'scheme':<8s} {'parameter':>18s} {'steps':>10s} {'loop (s)':>10s} "
          f"{'error':>10s}  status")
    for r in rows:
        steps = "" if math.isnan(r.steps) else fmt_steps(r.steps)
        loop = "" if math.isnan(r.loop_time_s) else f"{r.loop_time_s:.3g}"
        err = "" if math.isnan(r.error) else f"{r.error:.2e}"
        print(f"{r.case:<36s} {r.scheme:<8s} {r.param_name + ' ' + format(r.parameter, '.3g'):>18s} "
              f"{steps:>10s} {loop:>10s} {err:>10s}  {r.status}")
    print()
    print("\n".join(bench))
    print(f"\nwrote {out / 'report.csv'}, {out / 'report.md'}, {out / 'work_precision.png'} "
          f"in {total:.1f} s")
    return 0 if not any(r.status == "failed" for r in rows) else 1  # diverged is a result


def parse_cases(text: str) -> list[int]:
    cases = sorted({int(c) for c in text.split(",") if c.strip()})
    bad = [c for c in cases if c not in (1, 2, 3, 4)]
    if bad or not cases:
        raise SystemExit(f"epd report: --cases takes numbers from 1,2,3,4, got {text!r}")
    return cases


def cmd_report(args) -> int:
    return run_report(Path(args.out), args.quick, parse_cases(args.cases))


def register(subparsers) -> None:
    """Adds `epd report` (cli.py imports this module through MODULE_COMMANDS)."""
    import argparse

    p = subparsers.add_parser(
        "report", help="error vs LAMMPS loop time of nve/sphere and epd/integrate (CSV, MD, PNG)",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="runs/report",
                   help="folder for report.csv, report.md, work_precision.png and work/ "
                        "(default runs/report)")
    p.add_argument("--quick", action="store_true",
                   help="reduced ladders for CI smoke tests (under 60 s)")
    p.add_argument("--cases", default="1,2,3,4", help="reference cases to run (default 1,2,3,4)")
    p.set_defaults(func=cmd_report)
