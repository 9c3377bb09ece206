"""The one way the tools run LAMMPS and read its log.

run() starts .venv/bin/lmp (through mpiexec for nprocs > 1) on a deck in a work folder with -var
overrides, optionally behind a progress bar that follows the log as LAMMPS writes it
(progress.py), and returns an LmpRun: exit code, wall time, and the log read with
`lammps.formats.LogFile` (thermo columns) plus its last "Loop time" line (loop time, steps).
"""

from __future__ import annotations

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

REPO = Path(__file__).resolve().parents[2]
INPUTS = REPO / "inputs"
BIN = Path(sys.executable).parent
LOOP_LINE = re.compile(r"^Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms",
                       re.M)


def loop_line(text: str) -> tuple[float, int, int, int] | None:
    """(loop time in s, procs, steps, atoms) of the last "Loop time of ..." line of a log text:
    the step count of a run that fix halt ended between thermo outputs."""
    found = LOOP_LINE.findall(text)
    if not found:
        return None
    t, procs, steps, atoms = found[-1]
    return float(t), int(procs), int(steps), int(atoms)


def thermo(log: Path, complete: bool = True) -> dict[str, np.ndarray]:
    """Thermo columns of the last run in a log (lammps.formats.LogFile).  With complete=False
    (a run that ended with an error, whose thermo block LogFile does not return) the rows after
    the last header."""
    from lammps.formats import LogFile

    log = Path(log)
    if not log.is_file():
        return {}
    runs = LogFile(str(log)).runs if complete else []
    if runs:
        return {k: np.asarray(v, dtype=float) for k, v in runs[-1].items()}
    header, data = None, []
    for line in log.read_text(errors="replace").splitlines():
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


@dataclasses.dataclass
class LmpRun:
    rc: int
    workdir: Path
    log: Path
    wall_s: float
    output: str = ""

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
        """(loop time in s, steps) of the last run in the log; nan when there is none."""
        found = loop_line(self.log.read_text(errors="replace")) if self.log.is_file() else None
        return (found[0], float(found[2])) if found else (math.nan, math.nan)

    def thermo(self) -> dict[str, np.ndarray]:
        return thermo(self.log, complete=self.ok)

    def summary(self) -> str:
        """First and last value of every thermo column of the last run, and its loop line."""
        th = self.thermo()
        if not th:
            return f"no thermo output in {self.log}"
        lines = [f"thermo of the last run in {self.log}:"]
        lines += [f"  {k:>12s}: first {v[0]:.6g}  last {v[-1]:.6g}" for k, v in th.items()]
        loop = [ln for ln in self.log.read_text().splitlines() if ln.startswith("Loop time")]
        if loop:
            lines.append("  " + loop[-1])
        return "\n".join(lines)


def variable_words(variables) -> list[str]:
    """-var NAME VALUE words of a dict (floats to 17 digits) or of (name, value) pairs."""
    items = variables.items() if isinstance(variables, dict) else variables
    words = []
    for key, value in items:
        words += ["-var", key, value if isinstance(value, str) else
                  (f"{value:.17g}" if isinstance(value, float) else str(value))]
    return words


def run(deck: Path | str, workdir: Path, variables=(), *, nprocs: int = 1,
        extra: list[str] | None = None, timeout: float | None = None, screen: bool = False,
        snapshot: bool = True, progress=None) -> LmpRun:
    """Run a deck (a path, or a name in inputs/) in workdir, log in workdir/log.lammps.

    snapshot: run a copy of the deck in workdir (LAMMPS reads its input as it goes: an edit of
    inputs/ during a long run cannot change the rest of it).  screen: LAMMPS's screen output goes
    to this terminal (else it is captured into LmpRun.output).  progress: a progress.Progress
    that follows the log while LAMMPS runs (the screen output is then switched off).  A run
    past its timeout is killed with its process group (rc -9)."""
    deck = Path(deck)
    if not deck.is_absolute() and not deck.is_file():
        deck = INPUTS / deck
    deck = deck.resolve()
    if not deck.is_file():
        raise SystemExit(f"epd: no such input deck: {deck}")
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    deck_arg = str(deck)
    if snapshot:
        shutil.copyfile(deck, workdir / deck.name)
        deck_arg = deck.name
    show_screen = screen and not (progress and progress.enabled)
    cmd = [str(BIN / "lmp"), "-in", deck_arg, "-log", "log.lammps", "-nocite",
           *([] if show_screen else ["-screen", "none"]), *variable_words(variables),
           *(extra or [])]
    if nprocs > 1:
        cmd = [str(BIN / "mpiexec"), "-n", str(nprocs), *cmd]
    if snapshot:                   # a work folder of the tools' own: keep the command there
        (workdir / "command.txt").write_text(" ".join(cmd) + "\n")
    log = workdir / "log.lammps"
    env = dict(os.environ, OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1"))
    start = time.perf_counter()
    pipe = None if show_screen else subprocess.PIPE
    # own process group, so that a run past its timeout is stopped with all its children
    proc = subprocess.Popen(cmd, cwd=workdir, stdout=pipe, stderr=subprocess.STDOUT if pipe
                            else None, text=True, env=env, stdin=subprocess.DEVNULL,
                            start_new_session=True)
    out = ""
    if progress:
        progress.follow(log, start)
    try:
        while True:
            try:
                out_part, _ = proc.communicate(timeout=0.5 if progress else timeout)
                out += out_part or ""
                rc = proc.returncode
                break
            except subprocess.TimeoutExpired:
                if timeout is not None and time.perf_counter() - start > timeout:
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.communicate()
                    rc, out = -9, f"ERROR: killed after {timeout:.0f} s (subprocess timeout)"
                    break
                if progress:
                    progress.update()
    except KeyboardInterrupt:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise
    finally:
        if progress:
            progress.close()
    return LmpRun(rc, workdir, log, time.perf_counter() - start, out)
