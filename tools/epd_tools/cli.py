"""`epd`: the project's command line.

  epd demo [--workdir DIR]      run inputs/in.demo and print a summary
  epd run DECK [-n N] [-q] [-- ...]  run any deck with the project's LAMMPS (mpiexec for -n > 1;
                                a progress bar on a terminal, LAMMPS's screen output otherwise)
  epd info                      where the plugin, the LAMMPS binary and the decks are
  epd plan | analyze | report | ablate ...   see `epd COMMAND --help`
"""

from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path

from . import plugin, progress, runner
from .runner import BIN, REPO

# Subcommands living in modules of their own: each module has register(subparsers), which adds
# its parser and sets `func`.
MODULE_COMMANDS = ("plan", "analyze", "report", "ablate", "paper")


def cmd_demo(args: argparse.Namespace) -> int:
    res = runner.run(REPO / "inputs" / "in.demo", Path(args.workdir), snapshot=False,
                     screen=True)
    if not res.ok:
        print(f"epd demo: LAMMPS failed with exit code {res.rc}; see {res.log}",
              file=sys.stderr)
        return res.rc
    print(res.summary())
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    """LAMMPS's screen output goes to the terminal, or, on a terminal and without --quiet, a
    progress bar follows the run (deposited particles, simulated time, steps, time left)."""
    extra = [w for w in args.lammps_args if w != "--"]
    deplog = Path(args.workdir) / args.deplog
    bar = progress.Progress(f"epd run {Path(args.deck).name}", progress.wanted(args.quiet),
                            deplog=deplog)
    res = runner.run(Path(args.deck), Path(args.workdir), nprocs=args.nprocs, extra=extra,
                     snapshot=False, screen=not args.quiet, progress=bar)
    if bar.enabled and res.ok:
        print(res.summary())
    elif not res.ok and res.output:
        print(res.output, file=sys.stderr, end="")
    return res.rc


def cmd_info(_args: argparse.Namespace) -> int:
    so = Path(plugin.plugin_dir()) / "epdplugin.so"
    print(f"plugin:  {so} ({'present' if so.is_file() else 'MISSING: run tools/setup.sh'})")
    print(f"lmp:     {BIN / 'lmp'}")
    print(f"decks:   {REPO / 'inputs'}")
    return 0 if so.is_file() else 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="epd", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("demo", help="run the demo deck and print a summary")
    p.add_argument("--workdir", default="runs/demo", help="folder for the run's output files")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("run", help="run a deck with the project's LAMMPS")
    p.add_argument("deck")
    p.add_argument("-n", "--nprocs", type=int, default=1, help="MPI ranks (mpiexec -n)")
    p.add_argument("--workdir", default=".", help="folder to run in")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="neither LAMMPS's screen output nor a progress bar")
    p.add_argument("--deplog", metavar="FILE", default="deposition.log",
                   help="deposition log (in the work folder) whose last run the progress bar "
                   "counts (default %(default)s)")
    p.add_argument("lammps_args", nargs=argparse.REMAINDER, help="further lmp arguments")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("info", help="show where the plugin and the decks are")
    p.set_defaults(func=cmd_info)

    for name in MODULE_COMMANDS:
        try:
            module = importlib.import_module(f".{name}", __package__)
        except ModuleNotFoundError as err:
            if err.name != f"{__package__}.{name}":
                raise
            continue
        module.register(sub)

    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
