"""`epd paper`: the paper's EPD example (section 3.1) end to end, the README's main job.

Runs inputs/in.paper_epd (100 particles, R uniform in 1-50 um, 1 mm box, |E| = 100 V/m toward
the x = 0 electrode) with fix epd/integrate to full deposition, analyses the run with
`epd analyze` (deposition time against radius, order by size class, deposit growth, packing
profile, v/v_inf like Fig 3, snapshots like Fig 2) and prints a summary with the run's cost.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import analyze, progress, runner
from .deplog import read_deposition_log
from .runner import REPO

DECK = REPO / "inputs" / "in.paper_epd"


def run_paper_scene(workdir: Path, xfrac: float, ndump: int, extra: list[str],
                    quiet: bool = False, label: str = "epd paper") -> dict:
    """Run the deck into workdir (fresh deposition log), behind a progress bar unless quiet or
    without a terminal; returns the cost and the file paths."""
    workdir.mkdir(parents=True, exist_ok=True)
    deplog = workdir / "deposition.log"
    deplog.unlink(missing_ok=True)    # fix epd/integrate appends
    variables = ["-var", "xfrac", repr(xfrac), "-var", "ndump", str(ndump),
                 "-var", "deplog", deplog.name, "-var", "dumpfile", "dump.paper_epd", *extra]
    bar = progress.Progress(label, progress.wanted(quiet), deplog=deplog)
    res = runner.run(DECK, workdir, extra=variables, progress=bar)
    if not res.ok:
        raise SystemExit(f"epd paper: LAMMPS failed (exit {res.rc}): {res.error_line()}; see "
                         f"{res.log}")
    loop, steps = res.loop()
    th = res.thermo()
    times = read_deposition_log(deplog).time
    return dict(steps=int(steps) if steps == steps else int(th["Step"][-1]), loop_time=loop,
                thermo_time=float(th["Time"][-1]), wall_time=res.wall_s,
                dump=workdir / "dump.paper_epd", deplog=deplog,
                sim_time=float(times.max()) if times.size else float(th["Time"][-1]),
                ndeposited=int(times.size))


def add_progress_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="no progress bar (there is none without a terminal either)")


def add_var_option(parser: argparse.ArgumentParser) -> None:
    """--var NAME VALUE (repeatable): overrides of the paper deck's index variables."""
    parser.add_argument("--var", nargs=2, action="append", metavar=("NAME", "VALUE"),
                        help="override a variable of the paper deck (repeatable), "
                        "e.g. --var natoms 50")


def var_arguments(args: argparse.Namespace) -> list[str]:
    """The lmp command-line words of the --var options."""
    return [w for pair in (args.var or []) for w in ("-var", *pair)]


def cmd_paper(args: argparse.Namespace) -> int:
    workdir = Path(args.workdir)
    extra = var_arguments(args)
    print(f"epd paper: running {DECK.name} in {workdir} (xfrac {args.xfrac}) ...", flush=True)
    cost = run_paper_scene(workdir, args.xfrac, args.ndump, extra, args.quiet)
    print(f"epd paper: {cost['ndeposited']} particles deposited in {cost['sim_time']:.6g} s "
          f"({cost['sim_time'] / 3600:.3g} h) of simulated time, {cost['steps']} steps, "
          f"LAMMPS loop time {cost['loop_time']:.3g} s, wall time {cost['wall_time']:.3g} s")
    # the analysis's scene defaults are the deck's: inputs/paper_scene.toml
    rc = analyze.main([str(cost["dump"]), "--log", str(cost["deplog"]),
                       "--out", str(workdir / "analysis")])
    if rc == 0:
        print(f"epd paper: plots and tables in {workdir / 'analysis'}")
    return rc


def register(subparsers) -> None:
    p = subparsers.add_parser("paper", help="run the paper's EPD scene to full deposition, "
                              "analyse it and print a summary (the main job)",
                              description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--workdir", default="runs/paper", help="folder of the run (default %(default)s)")
    p.add_argument("--xfrac", type=float, default=0.05,
                   help="accuracy of the adaptive step (default %(default)s)")
    p.add_argument("--ndump", type=int, default=100,
                   help="dump interval in steps (the frames of the movie and the snapshots)")
    add_var_option(p)
    add_progress_options(p)
    p.set_defaults(func=cmd_paper)


if __name__ == "__main__":
    from .cli import main

    sys.exit(main(["paper", *sys.argv[1:]]))
