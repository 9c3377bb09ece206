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
     per-particle deposition times against a run at a 10x smaller xfrac; one more run with the
     accurate resistances (`-var resistance accurate`) gives the change of the deposition
     times against the paper's Eqs 17, 19 (row "4 paper scene, accurate resistances").
  5  the 10k polydisperse scene (inputs/in.polydisperse_10k, 10,000 particles at 100 per mm^3)
     to full deposition: error = largest relative error of the deposition times against a run
     at a 4x smaller xfrac; --quick: the same concentration with 1,000 particles.

Every run is a LAMMPS deck from inputs/ driven with -var overrides in DIR/work/...; the loop
time is LAMMPS's "Loop time".  Outputs: DIR/report.csv, DIR/report.md, DIR/work_precision.png.
The explicit scheme is run only where it needs at most MAX_EXPLICIT_STEPS steps; elsewhere
the table says how many it would need (estimated from its stability/accuracy time scale).
"""

from __future__ import annotations

import csv
import math
import os
import shutil
import subprocess
import time
from pathlib import Path

from .report_cases import case1, case2, case3
from .report_common import ERROR_FLOOR, OPTIONS, PAPER, V_INF, Row, fmt_steps
from .report_scene import case4
from .report_tenk import case5
from .runner import BIN, REPO

BENCH_CASE1_ERROR = 1e-6
BENCH_CASE2_ERROR = 1e-3
BENCH_CASE2_STEPS = 1000
BENCH_CASE4_WALL = 60.0
BENCH_CASE1_RATIO = 100.0
CASES = {1: case1, 2: case2, 3: case3, 4: case4, 5: case5}
CSV_HEADER = ["case", "scheme", "parameter", "steps", "loop_time_s", "error", "parameter_name",
              "status", "note"]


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
    if OPTIONS.repeats > 1:
        lines += ["", f"Loop times below 0.05 s are the smallest of up to {OPTIONS.repeats} "
                  "identical "
                  "runs (timer noise on a shared machine)."]
    lines += ["", "Errors: case 1 max |v - v_Eq24|/v_inf over the run (10 tau0); case 2 |t - t_ref|"
              "/t_ref with t_ref = [(h0 - h) + R ln(h0/h)]/v_inf; case 3 |t - t_ref|/t_ref against "
              "the same scheme at 8x smaller dt/xfrac (the `reference` rows); case 4 max over "
              "particles of |t_i - t_i,ref|/t_i,ref against xfrac 10x smaller, except the row "
              "`accurate resistances`: there the largest change of a deposition time with "
              "the Jeffrey-Onishi / Brenner resistances against the paper's Eqs 17, 19 at the "
              "same xfrac (a model change, not plotted). Loop time = LAMMPS "
              "`Loop time` (one core). Error 0 (exact to round-off) is plotted at "
              f"{ERROR_FLOOR:g}.", ""]
    path.write_text("\n".join(lines))


def plot(rows: list[Row], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    titles = {1: "1: free speed-up (Eq 24)", 2: "2: approach to the electrode",
              3: "3: head-on approach (a: lubrication, b: + vdW)", 4: "4: paper EPD scene",
              5: "5: polydisperse 10k scene"}
    fig, axes = plt.subplots(2, 3, figsize=(17, 9))
    axes.flat[-1].axis("off")
    styles = {"explicit": "o-", "fixed": "s-", "adapt": "^-"}
    for panel, ax in zip(sorted(titles), axes.flat):
        sel = [r for r in rows if r.panel == panel]
        series: dict[str, list[Row]] = {}
        for r in sel:
            if r.status in ("ok", "incomplete") and not math.isnan(r.error) \
                    and not math.isnan(r.loop_time_s) and r.role != "comparison":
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


def run_report(out: Path, quick: bool, cases: list[int], quiet: bool = False) -> int:
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    source = snapshot_plugin(out)
    plugin_used = plugin_identity(out.resolve() / "plugin" / "epdplugin.so")
    OPTIONS.repeats = 1 if quick else 3
    OPTIONS.quiet = quiet

    def log(row: Row) -> None:
        err = "" if math.isnan(row.error) else f" error {row.error:.2e}"
        loop = "" if math.isnan(row.loop_time_s) else f" loop {row.loop_time_s:.3g} s"
        steps = "" if math.isnan(row.steps) else f" steps {row.steps:.0f}"
        print(f"  [{time.perf_counter() - start:6.1f} s] {row.case} | {row.scheme} "
              f"{row.param_name} {row.parameter:.3g} | {row.status}{steps}{loop}{err}",
              flush=True)

    rows: list[Row] = []
    timings = {}
    for c in cases:
        print(f"epd report: case {c} ({'quick' if quick else 'full'})", flush=True)
        t0 = time.perf_counter()
        rows += CASES[c](out, quick, log)
        timings[c] = time.perf_counter() - t0
    total = time.perf_counter() - start
    bench = benchmarks(rows)
    meta = (f"Generated by `epd report{' --quick' if quick else ''} --cases "
            f"{','.join(map(str, cases))}` in {total:.0f} s ("
            + ", ".join(f"case {c}: {t:.0f} s" for c, t in timings.items()) +
            f"); LAMMPS {BIN / 'lmp'}, one core, OMP_NUM_THREADS=1. "
            f"v_inf = {V_INF:.4g} m/s (E = {PAPER['efield']:g} V/m, zeta = {PAPER['zeta']:g} V, "
            f"eps_r = {PAPER['permittivity']:g}, mu = {PAPER['viscosity']:g} Pa s); rho_p = "
            f"{PAPER['rho_p']:g}, rho_f = {PAPER['rho_f']:g} kg/m^3 (inputs/paper_scene.toml). "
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
    bad = [c for c in cases if c not in CASES]
    if bad or not cases:
        raise SystemExit(f"epd report: --cases takes numbers from 1,2,3,4,5, got {text!r}")
    return cases


def cmd_report(args) -> int:
    return run_report(Path(args.out), args.quick, parse_cases(args.cases), args.quiet)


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
    p.add_argument("--cases", default="1,2,3,4,5",
                   help="reference cases to run (default 1,2,3,4,5)")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress bars (there are none without a terminal either)")
    p.set_defaults(func=cmd_report)
