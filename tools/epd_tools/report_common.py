"""Shared parts of `epd report`: the scene (inputs/paper_scene.toml), one row of the report,
running a deck (runner.run with repeats of sub-0.05 s runs and a transient progress bar)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from . import core, progress, runner
from .runner import LmpRun
from .scene import paper

PAPER = paper()
HMIN = PAPER["hmin"]
HCAP = 1.001                   # case 3b target gap / hmin (capture)
SCENE = core.Scene()           # the paper's scene (inputs/paper_scene.toml), as the decks
V_INF = core.smoluchowski_speed(SCENE)            # Eq 3, from the C++ core

MAX_EXPLICIT_STEPS = 2_000_000
ERROR_FLOOR = 1e-17            # exact (0) errors are plotted here


@dataclasses.dataclass
class Options:
    repeats: int = 1           # full mode repeats short runs (run_lmp)
    quiet: bool = False        # no progress bars


OPTIONS = Options()


def tau0(radius: float) -> float:
    """Eq 25 with the added mass (rho = rho_p + rho_f / 2), from the C++ core."""
    return float(core.speed_up_time(SCENE, radius))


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
    role: str = "ladder"   # ladder | reference | estimate | comparison (a model change)

    def csv_row(self) -> list:
        def num(v, fmt="{:.6g}"):
            return "" if v is None or (isinstance(v, float) and math.isnan(v)) else fmt.format(v)
        return [self.case, self.scheme, num(self.parameter), num(self.steps, "{:.0f}"),
                num(self.loop_time_s), num(self.error, "{:.3e}"), self.param_name, self.status,
                self.note]



# --- deposition times of two runs of the same scene ---------------------------------------------
def relative_errors(dep: dict[int, float], ref: dict[int, float]) -> tuple[list[int], np.ndarray]:
    """The ids deposited in both runs and |t - t_ref| / t_ref of their deposition times."""
    common = sorted(set(dep) & set(ref))
    return common, np.array([abs(dep[i] - ref[i]) / ref[i] for i in common])


def time_change(base: dict[int, float], other: dict[int, float]) -> dict:
    """Per particle deposited in both: (t_other - t_base) / t_base. Median and largest |change|
    (with its id and sign), mean signed change, count, and the last deposition times."""
    common = sorted(set(base) & set(other))
    if not common:
        return dict(n=0, median=math.nan, largest=math.nan, worst=-1, mean=math.nan,
                    last_base=math.nan, last_other=math.nan)
    change = np.array([(other[i] - base[i]) / base[i] for i in common])
    k = int(np.argmax(np.abs(change)))
    return dict(n=len(common), median=float(np.median(np.abs(change))), largest=float(change[k]),
                worst=common[k], mean=float(np.mean(change)), last_base=max(base.values()),
                last_other=max(other.values()))


def describe_change(c: dict, what: str) -> str:
    """One sentence on time_change(base, other): what = the change (e.g. 'accurate resistances')."""
    if c["n"] == 0:
        return f"{what}: no particle deposited in both runs"
    return (f"{what}: deposition times change by {100 * c['mean']:+.2f} % on average "
            f"(median |change| {100 * c['median']:.2f} %, largest {100 * c['largest']:+.2f} % at "
            f"id {c['worst']}) over {c['n']} particles; last deposition {c['last_base']:.6g} s -> "
            f"{c['last_other']:.6g} s")


# --- running LAMMPS ----------------------------------------------------------------------------
def run_lmp(deck: str, workdir: Path, variables: dict, timeout: float = 300.0) -> LmpRun:
    """Runs inputs/DECK in workdir with -var overrides.  Runs are deterministic, so a run whose
    loop time is below 0.05 s (timer noise on a shared machine) is repeated up to
    OPTIONS.repeats times and the smallest loop time is kept; the files are those of the last
    repeat."""
    def once() -> LmpRun:
        bar = progress.Progress(f"  {workdir.parent.name}/{workdir.name}",
                                progress.wanted(OPTIONS.quiet), leave=False)
        return runner.run(deck, workdir, variables, timeout=timeout, progress=bar)

    res = once()
    best = res.loop()[0] if res.ok else math.nan
    for _ in range(OPTIONS.repeats - 1):
        if not (res.ok and best < 0.05):
            break
        again = once()
        if not again.ok:
            break
        best = min(best, again.loop()[0])
        res = again
    res.best_loop = best
    return res


def loop(res: LmpRun) -> tuple[float, float]:
    """(loop time, steps) of a run_lmp result: the smallest loop time over its repeats."""
    t, steps = res.loop()
    return (t if math.isnan(res.best_loop) else min(t, res.best_loop)), steps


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
