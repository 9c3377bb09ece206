"""A progress bar for a LAMMPS run (tqdm), fed by the log as LAMMPS writes it.

Progress(label, ...) follows log.lammps: "Created N atoms" gives the total, each thermo row the
step, the simulated time (the `Time` column) and the number deposited (the `f_integ` column of
fix epd/integrate, or the atoms of the deposition log, which has every event at once).  The bar counts deposited particles (its
remaining-time estimate is tqdm's, from the deposition rate); without a deposition count it
counts steps.  It is off with quiet=True or when stderr is not a terminal.
"""

from __future__ import annotations

import re
import shutil
import sys
import time
from pathlib import Path

_CREATED = re.compile(r"^Created (\d+) atoms", re.M)


def wanted(quiet: bool) -> bool:
    """Show progress bars: not --quiet, and stderr is a terminal."""
    return not quiet and sys.stderr.isatty()


class Progress:
    def __init__(self, label: str, enabled: bool, deplog: Path | None = None,
                 total: int | None = None, leave: bool = True):
        self.label, self.enabled, self.leave = label, enabled, leave
        self.deplog, self.total = deplog, total
        self.bar = None
        self._log = None
        self._offset = 0
        self._partial = ""
        self._header: list[str] | None = None
        self.step = self.time = None
        self.deposited = 0

    def __bool__(self) -> bool:
        return self.enabled

    def follow(self, log: Path, start: float) -> None:
        self._log, self._start = Path(log), start
        if self.enabled:
            from tqdm import tqdm

            # a terminal of unknown size (0 x 0, e.g. under `script`) counts as 100 x 20: tqdm
            # hides every bar below the terminal's last row
            size = shutil.get_terminal_size((100, 20))
            self.bar = tqdm(total=self.total, desc=self.label, unit="dep", leave=self.leave,
                            ncols=size.columns, nrows=size.lines, file=sys.stderr)

    def _read(self) -> None:
        if self._log is None or not self._log.is_file():
            return
        with open(self._log, "r", errors="replace") as fh:
            fh.seek(self._offset)
            text = fh.read()
            self._offset = fh.tell()
        text, self._partial = self._partial + text, ""
        lines = text.split("\n")
        self._partial = lines.pop()               # an unfinished last line waits
        for line in lines:
            created = _CREATED.match(line)
            if created and self.total is None:
                self.total = int(created.group(1))
            words = line.split()
            if words[:1] == ["Step"]:
                self._header = words
            elif self._header and len(words) == len(self._header):
                try:
                    row = dict(zip(self._header, map(float, words)))
                except ValueError:
                    continue
                self.step = int(row["Step"])
                self.time = row.get("Time", self.time)
                if "f_integ" in row:
                    self.deposited = max(self.deposited, int(row["f_integ"]))
            elif words[:2] == ["Loop", "time"]:
                self._header = None
        if self.deplog is not None and self.deplog.is_file():
            # the log has every event at once; the thermo only every nthermo steps
            # (of its last run: fix epd/integrate appends a "#" header and the run's events)
            ids = set()
            with open(self.deplog, errors="replace") as fh:
                for line in fh:
                    words = line.split()
                    if line.startswith("#"):
                        ids = set()
                    elif len(words) == 7:
                        ids.add(words[1])
            self.deposited = max(self.deposited, len(ids))

    def update(self) -> None:
        self._read()
        if self.bar is None:
            return
        if self.total is not None and self.bar.total != self.total:
            self.bar.total = self.total
        self.bar.n = self.deposited
        post = {}
        if self.time is not None:
            post["t"] = f"{self.time:.4g} s"
        if self.step is not None:
            post["steps"] = self.step
        self.bar.set_postfix(post, refresh=False)
        self.bar.refresh()

    def close(self) -> None:
        self.update()
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def follow_file(log: Path, label: str = "lammps", **kw) -> Progress:
    """A Progress that reads an existing log once (for tests and summaries)."""
    p = Progress(label, False, **kw)
    p.follow(log, time.perf_counter())
    p.update()
    return p
