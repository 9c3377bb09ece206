"""fix epd/integrate on the LIGGGHTS 3.8 host (build/liggghts-epd) against the LAMMPS plugin.

- 100 steps of the ten-particle deck and of two two-particle decks under fix epd/integrate
  (adaptive step) equal the LAMMPS plugin's to 1e-10 relative, deposition logs included; on 2
  Open MPI ranks they equal the LAMMPS plugin's on 2 ranks to 1e-10 and 1 rank to 1e-8.
- A restart mid-run continues as on LAMMPS; bad input stops with the LAMMPS error text.
Skipped, with the reason, without build/liggghts-epd.
"""

from __future__ import annotations

import numpy as np
import pytest

from lammps_runner import read_dump
from test_liggghts import (BAD_DECK, LIGGGHTS, STATE, assert_close, final_frame,
                           run_deck)

pytestmark = pytest.mark.skipif(
    not LIGGGHTS.exists(),
    reason="build/liggghts-epd is not built: LIGGGHTS 3.8 or Open MPI was missing when build/ "
           "was configured (apt-get install liggghts libliggghts-dev openmpi-bin libopenmpi-dev, "
           "then bash tools/setup.sh)")

INTEGRATOR = "epd/integrate adapt 0.01 1e-12 1e-3 deposit freeze log deposition.log"


@pytest.mark.parametrize("deck", ["in.ten_integrate", "in.two_field", "in.two_yukawa"])
def test_integrate_trajectory_equals_lammps(deck, tmp_path):
    frames, logs = {}, {}
    for host in ("liggghts", "lammps"):
        work = tmp_path / host
        run_deck(host, deck, work, steps=100, dump_every=10, integrator=INTEGRATOR)
        frames[host] = read_dump(work / "dump.forces")
        logs[host] = (work / "deposition.log").read_text()
    lig, lmp = frames["liggghts"], frames["lammps"]
    assert [f["timestep"] for f in lig] == list(range(0, 101, 10)) and len(lmp) == len(lig)
    assert np.max(np.abs(lig[-1]["x"] - lig[0]["x"])) > 0.0, "nothing moved: checks nothing"
    for a, b in zip(lig, lmp):
        assert_close(a, b, STATE, what=f"{deck} step {a['timestep']}")
    assert logs["liggghts"] == logs["lammps"], "the deposition logs differ"


def test_integrate_two_ranks(tmp_path):
    runs = {}
    for name, host, nprocs in (("lig1", "liggghts", 1), ("lig2", "liggghts", 2),
                               ("lmp2", "lammps", 2)):
        work = tmp_path / name
        proc = run_deck(host, "in.ten_integrate", work, nprocs=nprocs, steps=100,
                        dump_every=100, py=nprocs)
        assert nprocs == 1 or "on 2 procs" in proc.stdout
        runs[name] = final_frame(work)
    assert_close(runs["lig2"], runs["lmp2"], STATE, what="2 ranks, LIGGGHTS vs LAMMPS")
    # the solver's sums over ranks change only the last bits (measured 7.5e-10)
    assert_close(runs["lig2"], runs["lig1"], STATE, rtol=1e-8, what="2 ranks vs 1")


def test_integrate_restart_continues_as_on_lammps(tmp_path):
    """in.ten_integrate to step 50, restart file, 50 more steps from it: the step history and
    deposition state come from the file on both hosts."""
    frames = {}
    for host in ("liggghts", "lammps"):
        work = tmp_path / host
        run_deck(host, "in.ten_write_restart", work, steps=50, dump_every=50,
                 first="in.ten_integrate")
        run_deck(host, "in.ten_restart", work, steps=50, dump_every=50, integrator=INTEGRATOR)
        frames[host] = final_frame(work)
        assert frames[host]["timestep"] == 100
    assert_close(frames["liggghts"], frames["lammps"], STATE, what="after restart")


FIELD = "fix f all epd/field efield 1 0 0 zeta -1e-3 viscosity 1e-3 permittivity 78 wall xlo 0"
BAD_INTEGRATE = [
    (FIELD, "fix i all epd/integrate frobnicate 1",
     "Unknown fix epd/integrate keyword: frobnicate"),
    (FIELD, "fix i all epd/integrate adapt 2 1e-12 1", "Fix epd/integrate adapt xfrac must be in "
     "(0, 1), got 2"),
    (FIELD, "fix i all epd/integrate deposit glue", "Fix epd/integrate deposit must be freeze or "
     "contact, got glue"),
    (FIELD, "fix i all epd/integrate hmin -1", "Fix epd/integrate hmin must be > 0, got -1"),
    (FIELD, "fix i all epd/integrate temperature 300", "Fix epd/integrate temperature requires "
     "the seed keyword"),
    ("", "fix i all epd/integrate", "Fix epd/integrate requires exactly one fix epd/field "
     "(found 0)"),
]


@pytest.mark.parametrize("field,command,message", BAD_INTEGRATE,
                         ids=[b[2][:40] for b in BAD_INTEGRATE])
def test_bad_integrate_input_is_a_liggghts_error_naming_the_style(field, command, message,
                                                                  tmp_path):
    for host in ("liggghts", "lammps"):
        work = tmp_path / host
        work.mkdir()
        (work / "in.bad").write_text(BAD_DECK.format(command=field, coeff=command,
                                                     diameter=6e-6))
        proc = run_deck(host, "in.bad", work, check=False)
        output = proc.stdout + proc.stderr
        assert proc.returncode != 0, f"{host} accepted: {command}"
        errors = [line for line in output.splitlines() if line.startswith("ERROR")]
        assert errors, f"{host} stopped without an ERROR line:\n{output[-2000:]}"
        assert message in errors[0], f"{host}: {errors[0]!r} does not say {message!r}"
