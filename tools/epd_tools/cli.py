"""`epd`: the project's command line.

  epd demo [--workdir DIR]      run inputs/in.demo and print a summary
  epd run DECK [-n N] [-- ...]  run any deck with the project's LAMMPS (and mpiexec for -n > 1)
  epd info                      where the plugin, the LAMMPS binary and the decks are
  epd plan | analyze | report | ablate ...   see `epd COMMAND --help`
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

import importlib

from . import plugin

# Subcommands living in modules of their own: each module has register(subparsers), which adds
# its parser and sets `func`.
MODULE_COMMANDS = ("plan", "analyze", "report", "ablate", "paper")

REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent


def run_deck(deck: Path, workdir: Path, nprocs: int = 1, extra: list[str] | None = None) -> int:
    """Run `deck` with .venv/bin/lmp inside workdir; returns LAMMPS's exit code."""
    deck = deck.resolve()
    if not deck.is_file():
        raise SystemExit(f"epd: no such input deck: {deck}")
    workdir.mkdir(parents=True, exist_ok=True)
    cmd = [str(BIN / "lmp"), "-in", str(deck), "-log", "log.lammps", *(extra or [])]
    if nprocs > 1:
        cmd = [str(BIN / "mpiexec"), "-n", str(nprocs), *cmd]
    env = dict(os.environ, OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1"))
    return subprocess.call(cmd, cwd=workdir, env=env)


def summarize_log(log: Path) -> str:
    from lammps.formats import LogFile

    runs = LogFile(str(log)).runs
    if not runs:
        return f"no thermo output in {log}"
    last = runs[-1]
    keys = list(last)
    lines = [f"thermo of the last run in {log}:"]
    for key in keys:
        lines.append(f"  {key:>12s}: first {float(last[key][0]):.6g}  last {float(last[key][-1]):.6g}")
    loop = [line for line in log.read_text().splitlines() if line.startswith("Loop time")]
    if loop:
        lines.append("  " + loop[-1])
    return "\n".join(lines)


def cmd_demo(args: argparse.Namespace) -> int:
    workdir = Path(args.workdir)
    rc = run_deck(REPO / "inputs" / "in.demo", workdir)
    if rc != 0:
        print(f"epd demo: LAMMPS failed with exit code {rc}; see {workdir / 'log.lammps'}",
              file=sys.stderr)
        return rc
    print(summarize_log(workdir / "log.lammps"))
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    return run_deck(Path(args.deck), Path(args.workdir), args.nprocs, args.lammps_args)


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
