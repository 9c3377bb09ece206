"""fix epd/integrate on the LIGGGHTS 3.8 host (build/liggghts-epd) against the LAMMPS plugin.

- 100 steps of the ten-particle deck and of two two-particle decks under fix epd/integrate
  (adaptive step) equal the LAMMPS plugin's to 1e-10 relative, deposition logs included; on 2
  Open MPI ranks they equal the LAMMPS plugin's on 2 ranks to 1e-10 and 1 rank to 1e-8.
- The paper scene (inputs/liggghts/in.paper_epd: pair gran through hybrid/overlay, fix wall/gran
  for the electrode) deposits all 100 particles on 1 and 2 ranks. Its deposition times equal
  those of the LAMMPS deck run with `newton off` (what LIGGGHTS's granular styles need) to 1e-10
  on the same number of ranks (measured: identical), and those of the LAMMPS deck as it is
  (newton on) within PAPER_RTOL, the scale of the scene's discretisation error (`epd report`:
  5.5e-4 at xfrac 0.01 against 0.001; measured 1.9e-4). By default 1 and 2 ranks agree to the
  last bits only (measured 1.7e-5, median 3e-10: the pair styles sum forces, and the solver its dot products,
  in an order that depends on the decomposition); with `reproducible yes` they are the same bits
  (the issue's 1e-8; measured: identical), and equal to the LAMMPS plugin's run with
  `reproducible yes` on 1 and on 2 ranks.
- A restart mid-run continues as on LAMMPS; bad input stops with the LAMMPS error text.
Skipped, with the reason, without build/liggghts-epd.
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from lammps_runner import REPO, read_dump
from test_liggghts import (BAD_DECK, DECKS, LIGGGHTS, RTOL, STATE, assert_close, final_frame,
                           run_deck)

pytestmark = pytest.mark.skipif(
    not LIGGGHTS.exists(),
    reason="build/liggghts-epd is not built: LIGGGHTS 3.8 or Open MPI was missing when build/ "
           "was configured (apt-get install liggghts libliggghts-dev openmpi-bin libopenmpi-dev, "
           "then bash tools/setup.sh)")

INTEGRATOR = "epd/integrate adapt 0.01 1e-12 1e-3 deposit freeze log deposition.log"
PAPER_RTOL = 5.5e-4
LAMMPS_PAPER = REPO / "inputs" / "in.paper_epd"


def deposition_log(path) -> dict[int, tuple[float, float, int]]:
    """id -> (time, radius, touched) of a deposition log."""
    events = {}
    for line in path.read_text().splitlines():
        if line.startswith("#") or not line.strip():
            continue
        t, i, r, _, _, _, touched = line.split()
        events[int(i)] = (float(t), float(r), int(touched))
    return events


def largest_time_error(a: dict, b: dict) -> float:
    assert sorted(a) == sorted(b), "not the same particles deposited"
    return max(abs(a[k][0] - b[k][0]) / b[k][0] for k in b)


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


def run_paper(host, work, nprocs=1, **variables):
    work.mkdir(parents=True)
    if host == "liggghts":
        for name in ("in.paper_epd", "data.paper_epd"):
            shutil.copy(DECKS / name, work / name)
        deck = "in.paper_epd"
    else:
        shutil.copy(LAMMPS_PAPER, work / "in.paper_lammps")
        deck = "in.paper_lammps"
        variables.setdefault("ndump", 0)
    proc = run_deck(host, deck, work, nprocs=nprocs, nthermo=100000, deplog="deposition.log",
                    **variables)
    return proc, deposition_log(work / "deposition.log")


def by_particle(events: dict) -> dict:
    """The events keyed by radius: the LAMMPS deck numbers atoms by rank on 2 ranks."""
    return {round(r, 18): (t, r, touched) for t, r, touched in events.values()}


def test_paper_scene_deposits_as_on_lammps(tmp_path):
    """The default sums (reproducible no) on both hosts: LIGGGHTS equals the LAMMPS plugin with
    newton off bit for bit on 1 and on 2 ranks."""
    proc, lig1 = run_paper("liggghts", tmp_path / "lig1", reproducible="no")
    assert "paper_epd: 100 deposited, 100 at rest" in proc.stdout
    _, lig2 = run_paper("liggghts", tmp_path / "lig2", nprocs=2, reproducible="no")
    _, lmp_off = run_paper("lammps", tmp_path / "lmp_off", newton="off")
    _, lmp_off2 = run_paper("lammps", tmp_path / "lmp_off2", nprocs=2, newton="off")
    _, lmp = run_paper("lammps", tmp_path / "lmp")
    assert len(lig1) == len(lig2) == len(lmp) == 100
    assert largest_time_error(lig1, lmp_off) <= RTOL
    assert largest_time_error(by_particle(lig2), by_particle(lmp_off2)) <= RTOL
    assert {k: e[2] for k, e in lig1.items()} == {k: e[2] for k, e in lmp.items()}
    err = largest_time_error(lig1, lmp)
    assert err <= PAPER_RTOL, f"deposition times differ from LAMMPS's by {err:.3g}"
    err2 = largest_time_error(lig2, lig1)
    assert err2 <= PAPER_RTOL, f"2 ranks differ from 1 by {err2:.3g}"


def test_paper_scene_reproducible_on_two_ranks(tmp_path):
    """The issue's target: the paper scene's deposition times on 2 Open MPI ranks equal the 1-rank
    run to 1e-8 relative. With `reproducible yes` they are the same bits, as are the LAMMPS
    plugin's on 1 and 2 MPICH ranks (its 2-rank run numbers the atoms differently: compared by
    radius)."""
    _, lig1 = run_paper("liggghts", tmp_path / "lig1")    # the deck's default: reproducible yes
    _, lig2 = run_paper("liggghts", tmp_path / "lig2", nprocs=2)
    _, lmp1 = run_paper("lammps", tmp_path / "lmp1", newton="off", reproducible="yes")
    _, lmp2 = run_paper("lammps", tmp_path / "lmp2", nprocs=2, newton="off", reproducible="yes")
    assert len(lig1) == len(lig2) == len(lmp1) == len(lmp2) == 100
    assert largest_time_error(lig2, lig1) <= 1e-8
    assert lig2 == lig1, "2 ranks do not give the bits of 1 rank"
    def times(events):    # by radius, without `touched` (an atom ID)
        return {r: t for r, (t, _, _) in by_particle(events).items()}

    assert times(lmp1) == times(lig1), "LAMMPS and LIGGGHTS differ"
    assert times(lmp2) == times(lmp1), "LAMMPS: 2 ranks differ from 1"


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
    (FIELD, "fix i all epd/integrate reproducible maybe", "Fix epd/integrate reproducible must "
     "be yes or no, got maybe"),
    (FIELD, "fix i all epd/integrate friction -0.5", "Fix epd/integrate friction must be >= 0, "
     "got -0.5"),
    (FIELD, "fix i all epd/integrate deposit freeze friction 0.3", "Fix epd/integrate friction > "
     "0 requires deposit contact"),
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


FRICTION_DECK = """# A sphere at the gap hmin on the electrode, field with a tangential part, friction.
variable integrator index "epd/integrate adapt 0.05 1e-12 1.0 inertia no deposit contact &
  friction {friction} hmin 4e-10 log none"
include common_start.in
region box block 0 1e-4 0 1e-4 0 1e-4 units box
create_box 1 box
create_atoms 1 single 3.0004e-6 5e-5 5e-5 units box
set atom 1 diameter 6e-6 density 2500
fix field all epd/field efield 100 40 -30 zeta -1e-3 viscosity 1e-3 permittivity 78 &
  fluid_density 1000 wall xlo 0 wall_hmin 4e-10
include common_end.in
"""


@pytest.mark.parametrize("friction", [0.3, 0.6])
def test_friction_on_the_electrode_as_on_lammps(friction, tmp_path):
    """deposit contact friction MU on LIGGGHTS: a 3-um sphere held on the electrode, |E_t| / E_n
    = 0.5, 20 adaptive steps: the same numbers as the LAMMPS plugin (1e-10), sliding along E_t
    at (1 - 2 MU) v_inf,t (MU 0.3) or sticking (MU 0.6, tangential velocity 0 to round-off)."""
    frames = {}
    for host in ("liggghts", "lammps"):
        work = tmp_path / host
        work.mkdir()
        (work / "in.friction").write_text(FRICTION_DECK.format(friction=friction))
        run_deck(host, "in.friction", work, steps=20, dump_every=20)
        frames[host] = final_frame(work)
    assert_close(frames["liggghts"], frames["lammps"], STATE, what="friction")
    vinf_t = 8.8541878128e-12 * 78 * -1e-3 * np.array([40.0, -30.0]) / 1e-3    # Eq 3
    want = max(0.0, 1.0 - 2.0 * friction) * vinf_t
    got = np.array([frames["liggghts"]["vy"][0], frames["liggghts"]["vz"][0]])
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12 * np.abs(vinf_t).max())
