"""`epd report` case 5: the 10k polydisperse scene (inputs/in.polydisperse_10k) to full deposition,
deposition times against a run at a 4x smaller xfrac (10x would take an hour on one core)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .report_common import Row, loop, relative_errors, run_lmp
from .report_scene import deposition_times, finished, scene_status

DECK = "in.polydisperse_10k"
NATOMS, BOX = 10000, 4.6416e-3        # the deck's scene: 100 particles per mm^3
QUICK_NATOMS = 1000                   # --quick: the same concentration, 10x fewer particles


def case5(out: Path, quick: bool, log) -> list[Row]:
    natoms = QUICK_NATOMS if quick else NATOMS
    box = BOX * (natoms / NATOMS) ** (1.0 / 3.0)
    case = f"5 polydisperse {natoms // 1000}k scene"
    default = 0.05                     # the deck's xfrac
    ladder = [default] if quick else [0.1, default]
    ref_p = default / 4.0
    walltime = 60 if quick else 600    # per run (LAMMPS timer timeout), s
    results = {}
    for p in [default, ref_p] + [p for p in ladder if p != default]:
        limit = walltime if p != ref_p else 8 * walltime
        res = run_lmp(DECK, out / "work" / "case5" / f"n{natoms}_xfrac_{p:g}",
                      dict(natoms=natoms, L=f"{box:.6g}", xfrac=p, maxsteps=50_000_000,
                           walltime=f"{limit:.0f}", nthermo=1000, ndump=0,
                           deplog="deposition.log"), timeout=limit + 300)
        results[p] = (res, deposition_times(res))
    ref = results[ref_p][1]
    rows = []
    for p in ladder + [ref_p]:
        res, dep = results[p]
        row = Row(case, 5, "adapt", "xfrac", p, series="adapt", wall_s=res.wall_s,
                  role="reference" if p == ref_p else "ladder")
        if not res.ok:
            row.status, row.note = res.failure()
        else:
            row.loop_time_s, row.steps = loop(res)
            row.note = scene_status(res, dep)
            if p != ref_p and ref:
                common, err = relative_errors(dep, ref)
                if len(err):
                    row.error = float(err.max())
                    row.note += (f"; against xfrac {ref_p:g} over {len(common)} particles: "
                                 f"median error {np.median(err):.1e}, "
                                 f"{int((err > 1e-3).sum())} above 1e-3")
            if p == ref_p:
                row.status = "reference"
            if not (finished(results[p]) and finished(results[ref_p])):
                row.status = "incomplete"
        rows.append(row)
        log(row)
    return rows
