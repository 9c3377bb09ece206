"""No NaN from any input (issue 12): what the model cannot take is refused with an error naming
the style and the atom or the limit; a number that is not finite in a force, a resistance, a
velocity or a step is an error at once, naming the atom, the step and the term.

The base deck is the one of the issue: two spheres (R = 10 and 20 um) 5 um apart, fix epd/field +
fix epd/integrate + pair_style hybrid/overlay epd/lubricate epd/vdw, 50 steps. Each case changes
one thing; `test_issue_deck_runs` shows that the unchanged deck runs to finite numbers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lammps_runner import read_dump
from test_bad_input import assert_clean_error, assert_no_crash, run_checked

PAIR = ("pair_style hybrid/overlay epd/lubricate 1e-3 epd/vdw\n"
        "pair_coeff * * epd/lubricate\npair_coeff * * epd/vdw 5e-20")
FIELD = ("fix field all epd/field efield 100 0 0 zeta -1e-3 viscosity 1e-3 permittivity 78 "
         "wall xlo 0")
INTEGRATE = "fix int all epd/integrate log dep.log"


def issue_deck(change="", pair=PAIR, field=FIELD, integrate=INTEGRATE, before_fixes="",
               run="run 50"):
    """The issue's deck; `change` goes after the atoms are set, `before_fixes` before the fixes."""
    return f"""units si
atom_style sphere
boundary f p p
region box block 0 1e-3 0 1e-3 0 1e-3
create_box 1 box
create_atoms 1 single 3e-4 5e-4 5e-4
create_atoms 1 single 3.35e-4 5e-4 5e-4
set atom 1 diameter 2e-5 density 2500
set atom 2 diameter 4e-5 density 2500
{change}
neighbor 1e-5 bin
comm_modify vel yes
timestep 1e-6
{pair}
{before_fixes}
{field}
{integrate}
dump d all custom 10 dump.txt id x y z vx vy vz fx fy fz
dump_modify d format float %.17g sort id
{run}
"""


def test_issue_deck_runs(tmp_path):
    """The unchanged deck runs and every number in it stays finite: each case below fails
    because of its one change."""
    res = run_checked(issue_deck(), tmp_path)
    assert_no_crash(res)
    assert res.returncode == 0 and not res.error_lines, res.output[-3000:]
    frames = read_dump(tmp_path / "dump.txt")
    assert len(frames) == 6
    for fr in frames:
        for k in ("x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz"):
            assert np.all(np.isfinite(fr[k])), (k, fr["timestep"])


POINT = (r"atom 1 has radius 0 <= 0", r"extended")

# name: (deck, style named, further patterns)
CASES = {
    # --- atoms of radius 0 (a point particle, legal in atom_style sphere)
    "issue-diameter-0": (issue_deck("set atom 1 diameter 0"), "epd/", POINT),
    "lubricate-diameter-0": (issue_deck("set atom 1 diameter 0", pair=(
        "pair_style epd/lubricate 1e-3\npair_coeff * *"), field="", integrate="",
        run="run 0"), "Pair style epd/lubricate", POINT),
    "vdw-diameter-0": (issue_deck("set atom 1 diameter 0", pair=(
        "pair_style epd/vdw\npair_coeff * * 5e-20"), field="", integrate="", run="run 0"),
        "Pair style epd/vdw", POINT),
    "field-diameter-0": (issue_deck("set atom 2 diameter 0", pair="",
                                    integrate="fix nve all nve"),
                         "Fix epd/field", (r"atom 2 has radius 0 <= 0",)),
    # fix epd/integrate before fix epd/field: its init() runs first
    "integrate-diameter-0": (issue_deck("set atom 1 diameter 0", pair="",
                                        before_fixes=INTEGRATE, integrate=""),
                             "Fix epd/integrate", POINT),
    # the radius goes to 0 during the run (fix adapt): the per-step check of fix epd/field
    "field-radius-0-during-run": (issue_deck(
        pair="", before_fixes="variable d equal 2e-5*(step<5)\n"
        "fix shrink all adapt 1 atom diameter v_d reset no", integrate="fix nve all nve")
        .replace("atom_style sphere", "atom_style sphere 1"),
        "Fix epd/field", (r"atom \d has radius 0 <= 0", r"at step 5")),
    # --- values whose forces or resistances overflow: refused with the limit stated
    "issue-hamaker-1e300": (issue_deck(pair=PAIR.replace("5e-20", "1e300")), "Pair style epd/vdw",
                            (r"van der Waals force", r"A_H = 1e\+300", r"limit 1e\+100 N")),
    "hamaker-1e90": (issue_deck(pair=PAIR.replace("5e-20", "1e90")), "Pair style epd/vdw",
                     (r"reaches 1\.04\d*e\+103 N", r"limit 1e\+100 N")),
    "vdw-hmin-1e-200": (issue_deck(pair=PAIR.replace("epd/vdw\n", "epd/vdw hmin 1e-200\n")),
                        "Pair style epd/vdw", (r"hmin 1e-200", r"limit 1e\+100 N")),
    "lubricate-mu-1e300": (issue_deck(pair=PAIR.replace("1e-3", "1e300")),
                           "Pair style epd/lubricate",
                           (r"lubrication resistance", r"mu = 1e\+300", r"limit 1e\+100 kg/s")),
    "field-zeta-1e300": (issue_deck(field=FIELD.replace("zeta -1e-3", "zeta -1e300")),
                         "Fix epd/field", (r"field force", r"zeta = -1e\+300", r"limit 1e\+100 N")),
    "field-efield-1e300": (issue_deck(field=FIELD.replace("100 0 0", "1e300 0 0")),
                           "Fix epd/field", (r"field force", r"limit 1e\+100 N")),
    "field-permittivity-1e300": (issue_deck(field=FIELD.replace("permittivity 78",
                                                                "permittivity 1e300")),
                                 "Fix epd/field", (r"field force", r"limit 1e\+100 N")),
    "field-gravity-1e300": (issue_deck(field=FIELD + " gravity 0 0 -1e300"), "Fix epd/field",
                            (r"gravity", r"limit 1e\+100 N")),
    "field-viscosity-1e300": (issue_deck(field=FIELD.replace("viscosity 1e-3", "viscosity 1e300")),
                              "Fix epd/field", (r"Stokes drag resistance", r"limit 1e\+100 kg/s")),
    "field-wall-hmin-1e-300": (issue_deck(field=FIELD + " wall_hmin 1e-300"), "Fix epd/field",
                               (r"wall lubrication resistance", r"wall_hmin 1e-300",
                                r"limit 1e\+100 kg/s")),
    # --- a number that is not finite during the run: an error at once, naming atom, step, term
    "field-total-force-inf": (issue_deck(before_fixes="variable big equal 1e308*10\n"
                                         "fix push all addforce v_big 0 0"),
                              "Fix epd/field",
                              (r"atom 1 has a non-finite total force", r"at step 0")),
    "field-velocity-inf": (issue_deck("variable vbig equal 1e308*10\n"
                                      "velocity all set v_vbig 0 0", pair="",
                                      integrate="fix nve all nve"),
                           "Fix epd/field", (r"atom 1 has a non-finite velocity", r"at step 0")),
    "integrate-force-inf": (issue_deck(integrate="variable big equal 1e308*10\n"
                                       "fix push all addforce v_big 0 0\n" + INTEGRATE),
                            "Fix epd/integrate",
                            (r"atom 1 has a non-finite force", r"at step 1")),
}

MPI_CASES = ["issue-diameter-0", "issue-hamaker-1e300", "integrate-force-inf",
             "field-radius-0-during-run"]


@pytest.mark.parametrize("case", list(CASES))
def test_refused(case, tmp_path):
    deck, style, patterns = CASES[case]
    assert_clean_error(run_checked(deck, tmp_path), style, patterns)


@pytest.mark.parametrize("case", MPI_CASES)
def test_refused_mpi(case, tmp_path):
    deck, style, patterns = CASES[case]
    assert_clean_error(run_checked(deck, tmp_path, nprocs=2), style, patterns)


def test_radius_0_of_a_type_the_style_does_not_compute(tmp_path):
    """pair_style hybrid/overlay: an atom of radius 0 whose type epd/vdw is not assigned to is
    refused by epd/lubricate (which computes its pairs), not by epd/vdw."""
    deck = issue_deck("set atom 2 type 2\nset atom 2 diameter 0", pair=(
        "pair_style hybrid/overlay epd/vdw epd/lubricate 1e-3\n"
        "pair_coeff 1 1 epd/vdw 5e-20\npair_coeff * * epd/lubricate"),
        field="", integrate="", run="run 0").replace("create_box 1 box", "create_box 2 box")
    res = run_checked(deck, tmp_path)
    assert_clean_error(res, "Pair style epd/lubricate", (r"atom 2 has radius 0 <= 0",))
    assert "epd/vdw" not in "\n".join(res.error_lines)


def test_large_finite_values_stay_finite(tmp_path):
    """Values far beyond the paper's but below the limits (A_H 1e-10 J, |E| 1e6 V/m, zeta 1 V):
    the run either stops with a LAMMPS error or ends with every number finite."""
    deck = issue_deck(pair=PAIR.replace("5e-20", "1e-10"),
                      field=FIELD.replace("100 0 0", "1e6 0 0").replace("-1e-3", "-1"))
    res = run_checked(deck, tmp_path)
    assert_no_crash(res)
    if res.returncode != 0:
        assert res.error_lines, res.output[-3000:]
        return
    for fr in read_dump(tmp_path / "dump.txt"):
        for k in ("x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz"):
            assert np.all(np.isfinite(fr[k])), (k, fr["timestep"])
    assert math.isfinite(res.thermo()["Step"][-1])
