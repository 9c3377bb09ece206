"""Benchmark harness of the EPD styles (issue 9): the cost of one step, its growth with N, size
ratio and MPI ranks, against lj/cut, lubricate/poly and granular.

    .venv/bin/python bench/run.py [--quick] [--ranks 1,2] [--sizes 1e3,1e4,1e5]
                                  [--phis 0.01,0.1,0.3] [--repeats 2] [--deposition paper,10k]

Writes bench/results.md and bench/results.csv (scenes, decks and logs go to runs/bench/).
Each case is its own LAMMPS run of a fixed number of steps on a scene written once by numpy
(bench/decks.py); the cases are interleaved, each repeated, and the smallest time is kept.
Times come from LAMMPS's "Loop time" and timer breakdown (`timer full`). On a shared host the
wall time includes the time the process waits for a core, so the ratios use the CPU time of the
loop (Loop time x "CPU use"), and both are reported. Not part of the test suite.
"""

from __future__ import annotations

import argparse
import csv
import datetime
import math
import platform
import re
import subprocess
import sys
import time
from pathlib import Path

BENCH = Path(__file__).resolve().parent
REPO = BENCH.parent
sys.path.insert(0, str(BENCH))
import decks  # noqa: E402
from lammps_runner import run_lammps  # noqa: E402

PAIR_CASES = ["lj", "lub", "vdw", "lubpoly", "lub_noff", "full", "gran"]
VARIANT_CASES = [c for c in decks.VARIANTS if c != "full"]
SECTIONS = ("Pair", "Neigh", "Comm", "Output", "Modify", "Other")


# ------------------------------------------------------------------------------ log reading
def parse_log(text: str) -> dict:
    """Loop time, CPU use, timer breakdown, neighbours, ghosts and memory of the last run."""
    out: dict = {}
    # The timed run is the last one of more than 0 steps (a deck ends with `run 0`, whose setup
    # reports the memory allocated by the timed run: the integrator's solver arrays included).
    loops = [m for m in re.finditer(
        r"^Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms", text, re.M)
        if int(m.group(3)) > 0]
    if not loops:
        return out
    loop, nprocs, steps, natoms = loops[-1].groups()
    out.update(loop=float(loop), nprocs=int(nprocs), steps=int(steps), natoms=int(natoms))
    tail = text[loops[-1].start():]
    cpu = re.search(r"^(\S+)% CPU use", tail, re.M)
    out["cpu_pct"] = float(cpu.group(1)) if cpu else 100.0
    for name in SECTIONS:
        row = re.search(rf"^{name}\s*\|([^\n]*)", tail, re.M)
        if row:
            cols = [c.strip() for c in row.group(1).split("|")]
            out[f"t_{name}"] = float(cols[1]) if cols[1] else math.nan      # avg time
            out[f"pct_{name}"] = float(cols[-1])
    m = re.search(r"^Nghost:\s+(\S+) ave", tail, re.M)
    out["nghost"] = float(m.group(1)) if m else math.nan
    m = re.search(r"^Ave neighs/atom = (\S+)", tail, re.M)
    out["neighs"] = float(m.group(1)) if m else math.nan
    m = re.search(r"^Neighbor list builds = (\d+)", tail, re.M)
    out["builds"] = int(m.group(1)) if m else 0
    mem = re.findall(r"Per MPI rank memory allocation \(min/avg/max\) = \S+ \| (\S+) \| \S+ Mbytes",
                     text)
    out["mem_mb"] = float(mem[-1]) if mem else math.nan          # after the timed run (peak)
    out["mem_setup_mb"] = float(mem[0]) if mem else math.nan     # at its setup
    return out


def max_rss_mb(path: Path) -> float:
    m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", path.read_text()) \
        if path.exists() else None
    return int(m.group(1)) / 1024.0 if m else math.nan


# ------------------------------------------------------------------------------ running
def run_case(deck_text: str, workdir: Path, ranks: int) -> dict:
    workdir.mkdir(parents=True, exist_ok=True)
    rss = workdir.resolve() / "time.txt"
    res = run_lammps(deck_text, workdir, nprocs=ranks, timeout=1800, check=False,
                     launcher=("/usr/bin/time", "-v", "-o", str(rss)))
    if res.returncode != 0:
        raise RuntimeError(f"{workdir}: " + "\n".join(res.output.splitlines()[-15:]))
    out = parse_log(res.log.read_text())
    out["loop_cpu"] = out["loop"] * out["cpu_pct"] / 100.0
    out["rss_mb"] = max_rss_mb(rss)
    return out


def steps_for(case: str, natoms: int, budget: float) -> int:
    """Fixed steps of a case: `budget` atom-steps for the integrator cases, 20x for pair-only."""
    scale = 1.0 if case.startswith("full") else 20.0
    return int(min(5000, max(2, round(scale * budget / natoms))))


def deposition_run(name: str, workdir: Path) -> dict:
    """Full deposition of a shipped deck (1 rank): steps, simulated time, loop time."""
    deck = REPO / "inputs" / ("in.paper_epd" if name == "paper" else "in.polydisperse_10k")
    args = ("-var", "ndump", "0", "-var", "deplog", "deposition.log")
    if name == "10k":
        args += ("-var", "maxsteps", "50000000")
    (workdir / "deposition.log").unlink(missing_ok=True)    # the fix appends to it
    res = run_lammps(deck.read_text(), workdir, timeout=7200, args=args, check=False)
    log = parse_log(res.log.read_text()) if res.log.exists() else {}
    thermo = res.thermo() if res.returncode == 0 else {}
    return dict(deck=deck.name, rc=res.returncode, steps=log.get("steps"),
                loop=log.get("loop"), cpu_pct=log.get("cpu_pct"),
                t_sim=float(thermo["Time"][-1]) if "Time" in thermo else math.nan,
                ndep=sum(1 for line in (workdir / "deposition.log").read_text().splitlines()
                         if line.strip() and not line.startswith("#"))
                if (workdir / "deposition.log").exists() else math.nan)


# ------------------------------------------------------------------------------ tables
def machine() -> str:
    lscpu = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
    get = lambda key: (re.search(rf"^{key}:\s+(.*)$", lscpu, re.M) or [None, "?"])[1]  # noqa
    load = Path("/proc/loadavg").read_text().split()[:3]
    cores = get(r"CPU\(s\)")
    return (f"{get('Model name')}, {cores} cores ({get('Hypervisor vendor')} guest), "
            f"{platform.system()} {platform.release()}; load average at the end {' '.join(load)}")


def fmt(x, digits=3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    if isinstance(x, int):
        return str(x)
    return f"{x:.{digits}g}"


def derive(rows: list[dict]) -> None:
    """Per-row rates and ratios (in place)."""
    by = {(r["scene"], r["case"], r["ranks"]): r for r in rows}
    for r in rows:
        core_s = r["loop_cpu"] * r["ranks"] if r["ranks"] > 1 else r["loop_cpu"]
        atom_steps = r["natoms"] * r["steps"]
        r["us_per_atom_step"] = 1e6 * core_s / atom_steps
        r["atom_steps_per_s_core"] = atom_steps / core_s
        r["wall_atom_steps_per_s"] = atom_steps / r["loop"]
        r["mem_bytes_per_atom"] = r["mem_mb"] * 2 ** 20 * r["ranks"] / r["natoms"]
        r["mem_setup_bytes_per_atom"] = (r.get("mem_setup_mb", math.nan) * 2 ** 20 * r["ranks"]
                                         / r["natoms"])
        r["comm_us_per_step"] = 1e6 * r.get("t_Comm", math.nan) / r["steps"]
        lj = by.get((r["scene"], "lj", r["ranks"]))
        r["x_lj"] = r["us_per_atom_step"] / lj["us_per_atom_step"] if lj else math.nan
        one = by.get((r["scene"], r["case"], 1))
        r["parallel_eff"] = (one["loop"] / (r["ranks"] * r["loop"])
                             if one and r["ranks"] > 1 else math.nan)


COLUMNS = ["scene", "family", "phi", "natoms", "case", "ranks", "steps", "loop", "cpu_pct",
           "loop_cpu", "atom_steps_per_s_core", "us_per_atom_step", "x_lj", "neighs", "nghost",
           "builds", "pct_Pair", "pct_Neigh", "pct_Comm", "pct_Modify", "comm_us_per_step",
           "mem_mb", "mem_bytes_per_atom", "mem_setup_bytes_per_atom", "rss_mb", "parallel_eff"]


def targets(rows: list[dict]) -> list[tuple[str, str, str, str]]:
    """(target, measured, where, met) for each target of issue 9 that this run measured."""
    by = {(r["scene"], r["case"], r["ranks"]): r for r in rows}
    out = []

    def worst(name, vals, limit, lower=False):
        vals = [(v, w) for v, w in vals if math.isfinite(v)]
        if not vals:
            return
        v, w = (min if lower else max)(vals)
        ok = v >= limit if lower else v <= limit
        out.append((name, fmt(v), w, "met" if ok else "**not met**"))

    one = [r for r in rows if r["ranks"] == 1]
    worst("(d) full EPD step <= 2x lj/cut per atom-step",
          [(r["x_lj"], r["scene"]) for r in one if r["case"] == "full"], 2.0)
    for case in ("lub", "vdw"):
        worst(f"(b) epd/{'lubricate' if case == 'lub' else 'vdw'} <= 1.2x lj/cut",
              [(r["x_lj"], r["scene"]) for r in one if r["case"] == case], 1.2)
    worst("(c) lubricate/poly / epd/lubricate (newton off) >= 5",
          [(by[(r["scene"], "lubpoly", 1)]["loop_cpu"] / r["loop_cpu"], r["scene"])
           for r in one if r["case"] == "lub_noff" and (r["scene"], "lubpoly", 1) in by], 5.0,
          lower=True)
    grow = []
    for r in one:
        if r["natoms"] == max(x["natoms"] for x in one) and r["natoms"] > 1000:
            small = [x for x in one if x["family"] == r["family"] and x["phi"] == r["phi"]
                     and x["case"] == r["case"] and x["natoms"] == 1000]
            if small:
                grow.append((r["us_per_atom_step"] / small[0]["us_per_atom_step"],
                             f"{r['case']} {r['family']} phi {r['phi']:g}"))
    if grow:
        worst(f"per-atom cost N = 1e3 -> {max(x['natoms'] for x in one):.0e} <= 1.3x",
              [g for g in grow if g[1].startswith("full ")], 1.3)
    worst("1:100 (neighbor multi) / 1-50 um per atom-step <= 2 (full step)",
          [(r["us_per_atom_step"] / by[(r["scene"].replace("ratio100", "poly"), "full", 1)]
            ["us_per_atom_step"], r["scene"]) for r in one
           if r["case"] == "full" and r["family"] == "ratio100"
           and (r["scene"].replace("ratio100", "poly"), "full", 1) in by], 2.0)
    two = [r for r in rows if r["ranks"] == 2 and r["case"] == "full"]
    if two:
        nmax = max(r["natoms"] for r in two)
        worst(f"2-rank parallel efficiency of the full step at N = {nmax:.0e} >= 0.85 (wall time)",
              [(r["parallel_eff"], r["scene"]) for r in two if r["natoms"] == nmax], 0.85,
              lower=True)
    worst("peak memory per particle (full) <= 2x granular alone",
          [(r["mem_bytes_per_atom"] / by[(r["scene"], "gran", r["ranks"])]["mem_bytes_per_atom"],
            r["scene"]) for r in one if r["case"] == "full" and (r["scene"], "gran", 1) in by],
          2.0)
    worst("memory per particle at setup (full) <= 2x granular alone (before the solver's arrays)",
          [(r["mem_setup_bytes_per_atom"]
            / by[(r["scene"], "gran", r["ranks"])]["mem_setup_bytes_per_atom"], r["scene"])
           for r in one if r["case"] == "full" and (r["scene"], "gran", 1) in by], 2.0)
    return out


def write_tables(best: dict, deps: list[dict], cmd: str, started: str, elapsed: float,
                 out: Path) -> None:
    rows = [dict(r) for r in best.values()]
    derive(rows)
    with open(out / "results.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow([fmt(r.get(c), 6) if isinstance(r.get(c), float) else r.get(c)
                        for c in COLUMNS])
    lines = [
        "# Benchmark of the EPD styles (issue 9)", "",
        f"Command: `{cmd}` ({started}, {elapsed / 60:.1f} min).  ",
        f"Machine: {machine()}.  ",
        "Times: the smallest of the repeats of LAMMPS's loop time; `us/atom-step` and "
        "`atom-steps/s/core` use the CPU time of the loop (Loop time x CPU use, times the "
        "ranks), since the host is shared; `wall` is the Loop time. `x lj` = us/atom-step over "
        "that of lj/cut on the same scene and ranks (same pairs). Memory = LAMMPS's per-rank "
        "allocation (x ranks / N) reported by a `run 0` after the timed run (so it includes "
        "what the run allocated: the integrator's solver arrays), `setup B/atom` the same at "
        "the timed run's setup; RSS = /usr/bin/time max RSS of the largest process. "
        "Comm = the Comm row of the timer breakdown. Parallel efficiency = wall(1 rank) / (2 wall(2 "
        "ranks)): on a shared 2-core host two ranks compete with other jobs, so it is a lower "
        "bound.", "",
        "## Targets", "", "| target | measured (worst) | where | |", "|---|---|---|---|"]
    lines += [f"| {t} | {m} | {w} | {ok} |" for t, m, w, ok in targets(rows)]
    lines += ["", "## Cases", ""]
    lines += [f"- `{k}`: {v}" for k, v in decks.CASES.items()]
    lines += ["", "## All runs", "",
              "| scene | case | ranks | steps | wall s | CPU % | atom-steps/s/core | us/atom-step "
              "| x lj | neighs/atom | ghosts/rank | Pair % | Neigh % | Comm % | Modify % "
              "| Comm us/step | MB/rank | bytes/atom | setup B/atom | RSS MB | par. eff. |",
              "|" + "---|" * 21]
    for r in rows:
        eff = fmt(r["parallel_eff"], 2)
        lines.append(
            f"| {r['scene']} | {r['case']} | {r['ranks']} | {r['steps']} | {fmt(r['loop'])} "
            f"| {fmt(r['cpu_pct'])} | {r['atom_steps_per_s_core']:.3g} "
            f"| {fmt(r['us_per_atom_step'])} | {fmt(r['x_lj'])} | {fmt(r['neighs'])} "
            f"| {fmt(r['nghost'])} | {fmt(r.get('pct_Pair'))} | {fmt(r.get('pct_Neigh'))} "
            f"| {fmt(r.get('pct_Comm'))} | {fmt(r.get('pct_Modify'))} "
            f"| {fmt(r['comm_us_per_step'])} | {fmt(r['mem_mb'])} "
            f"| {fmt(r['mem_bytes_per_atom'])} | {fmt(r['mem_setup_bytes_per_atom'])} "
            f"| {fmt(r['rss_mb'])} | {eff} |")
    if deps:
        lines += ["", "## Time to full deposition (1 rank, shipped decks, adaptive step)", "",
                  "| deck | exit | steps | simulated s | deposited | loop s (wall) | CPU % |",
                  "|---|---|---|---|---|---|---|"]
        lines += [f"| {d['deck']} | {d['rc']} | {d['steps']} | {fmt(d['t_sim'])} "
                  f"| {fmt(d['ndep'])} | {fmt(d['loop'])} | {fmt(d['cpu_pct'])} |" for d in deps]
    (out / "results.md").write_text("\n".join(lines) + "\n")


# ------------------------------------------------------------------------------ main
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="N 1e3,1e4 at phi 0.1, a smaller step budget (a few minutes)")
    ap.add_argument("--ranks", default="1,2")
    ap.add_argument("--sizes", default=None, help="N values (default 1e3,1e4,1e5)")
    ap.add_argument("--phis", default=None, help="volume fractions (default 0.01,0.1,0.3)")
    ap.add_argument("--phis-large", default="0.1",
                    help="the volume fractions run at N >= 1e5 (default 0.1)")
    ap.add_argument("--ratio-sizes", default="1e3,1e4",
                    help="N of the 1:100 scene (neighbor multi): at 1e5 its bins take 7.6 GB "
                         "per rank (15 GB for the full step)")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--budget", type=float, default=None,
                    help="atom-steps per integrator case (pair-only cases 20x); default 3e5, "
                         "quick 2e5")
    ap.add_argument("--deposition", default="paper",
                    help="full-deposition runs: paper, 10k (about 30 min), or none")
    ap.add_argument("--out", default=str(BENCH))
    ap.add_argument("--workdir", default=str(REPO / "runs" / "bench"))
    a = ap.parse_args(argv)
    sizes = [int(float(s)) for s in (a.sizes or ("1e3,1e4" if a.quick else "1e3,1e4,1e5"))
             .split(",")]
    phis = [float(p) for p in (a.phis or ("0.1" if a.quick else "0.01,0.1,0.3")).split(",")]
    ranks = [int(r) for r in a.ranks.split(",")]
    budget = a.budget or (2e5 if a.quick else 3e5)
    work = Path(a.workdir)

    big_phis = [float(p) for p in a.phis_large.split(",")]
    ratio_sizes = [int(float(x)) for x in a.ratio_sizes.split(",")]
    plan = []    # (scene, case)
    for n in sizes:
        for phi in (phis if n < 100000 else [p for p in phis if p in big_phis] or phis[:1]):
            plan += [(decks.Scene("poly", phi, n), c) for c in PAIR_CASES]
        ratio_phi = 0.1 if 0.1 in phis else phis[0]
        if n in ratio_sizes:
            plan += [(decks.Scene("ratio100", ratio_phi, n), c) for c in PAIR_CASES]
    vscene = decks.Scene("poly", 0.1 if 0.1 in phis else phis[0], 10000 if 10000 in sizes
                         else sizes[0])
    plan += [(vscene, c) for c in VARIANT_CASES]

    cmd = ("python bench/run.py " + " ".join(argv if argv is not None else sys.argv[1:])).strip()
    started = datetime.datetime.now().strftime("%Y-%m-%d %H:%M")
    t0 = time.time()
    geos = {}
    for scene, _ in plan:
        if scene not in geos:
            print(f"scene {scene.name}", flush=True)
            geos[scene] = decks.write_scene(scene, work / "scenes")
    best: dict = {}
    total = a.repeats * len(ranks) * len(plan)
    k = 0
    for rep in range(a.repeats):
        for nr in ranks:
            for scene, case in plan:
                k += 1
                # More ranks: the integrator variants are left out, and N < 1e4 unless it is
                # the only size (latency-bound on a shared 2-core host).
                if nr > 1 and (case in VARIANT_CASES or
                               (scene.natoms < 10000 and max(sizes) >= 10000)):
                    continue
                steps = steps_for(case, scene.natoms, budget)
                text = decks.deck(case, geos[scene], scene.family == "ratio100", steps)
                try:
                    r = run_case(text, work / "runs" / f"{scene.name}_{case}_np{nr}_r{rep}", nr)
                except RuntimeError as err:    # reported, not fatal
                    print(f"[{k}/{total}] {scene.name} {case} np{nr}: FAILED {err}", flush=True)
                    continue
                key = (scene, case, nr)
                wall = min(r["loop"], best[key]["loop"]) if key in best else r["loop"]
                if key not in best or r["loop_cpu"] < best[key]["loop_cpu"]:
                    best[key] = dict(r, scene=scene.name, family=scene.family, phi=scene.phi,
                                     case=case, ranks=nr)
                best[key]["loop"] = wall    # the smallest wall time, whichever repeat
                print(f"[{k}/{total}] {scene.name} {case} np{nr}: {r['loop']:.3g} s wall, "
                      f"{r['cpu_pct']:.0f}% CPU ({time.time() - t0:.0f} s)", flush=True)
            write_tables(best, [], cmd, started, time.time() - t0, Path(a.out))    # so far
    deps = []
    for name in [d for d in a.deposition.split(",") if d and d != "none"]:
        print(f"full deposition: {name}", flush=True)
        deps.append(deposition_run(name, work / f"deposition_{name}"))
    write_tables(best, deps, cmd, started, time.time() - t0, Path(a.out))
    print(f"wrote {Path(a.out) / 'results.md'} and results.csv ({(time.time() - t0) / 60:.1f} min)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
