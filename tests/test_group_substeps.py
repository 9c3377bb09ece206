"""Sub-steps of small isolated groups (fix epd/integrate substep_group N), as a user runs them.

* in.paper_epd (100 particles, R 1-50 um, unequal radii), seeds 1 and 3 with substep_group 64:
  full deposition, deposition times within 1e-3 of the same scene on global steps
  (substep_group 1, the default) at xfrac / 10, in fewer global steps;
* the cluster scene of test_integrate (four chains of five unequal spheres), each chain on one
  of two ranks: with substep_group 64, 1 and 2 ranks agree to round-off (1e-10), and groups
  converge like global steps (a group spanning two ranks takes the global step instead);
* a bad substep_group value is a LAMMPS error naming the keyword.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from lammps_runner import run_lammps
from test_decks import deck_text, read_deposition_log
from test_integrate import (CLUSTER_BOX, RHO_P, cluster_fixes, cluster_scene, header, pair_lines,
                            thermo_lines, write_sphere_data)

PAPER_FIX = "deposit ${deposit} hmin ${hmin} log ${deplog}"


def paper_deck(group: int) -> str:
    text = deck_text("paper_epd")
    assert PAPER_FIX in text
    return text.replace(PAPER_FIX, f"deposit ${{deposit}} hmin ${{hmin}} substep_group {group} "
                                   "log ${deplog}")


def run(deck, workdir, nprocs=1, **variables):
    args = []
    for key, value in variables.items():
        args += ["-var", key, str(value)]
    res = run_lammps(deck, workdir, nprocs=nprocs, args=tuple(args), timeout=300)
    assert res.returncode == 0 and not res.error_lines, res.error_lines
    return res


def steps_of(res) -> int:
    return int(re.findall(r"Loop time of \S+ on \d+ procs for (\d+) steps", res.output)[-1])


def compare_logs(a, b, tol):
    assert sorted(a) == sorted(b), "the same particles deposit"
    ta = np.array([a[k][0] for k in sorted(a)])
    tb = np.array([b[k][0] for k in sorted(a)])
    rel = np.abs(ta - tb) / tb
    assert rel.max() <= tol, f"deposition times differ by {rel.max():.3g} (relative)"
    return rel


@pytest.mark.parametrize("seed", [1, 3])
def test_paper_scene_groups_match_global_steps(seed, workdir):
    """The issue's accuracy target with groups: deposition times within 1e-3 of global steps at
    xfrac / 10 (as without groups), in fewer global steps than without groups."""
    logs, steps = {}, {}
    for group, xfrac in ((1, 0.01), (64, 0.01), (1, 0.001)):
        wd = workdir / f"group{group}_{xfrac}"
        res = run(paper_deck(group), wd, seed=seed, ndump=0, nthermo=100000, xfrac=xfrac)
        logs[group, xfrac] = read_deposition_log(wd / "deposition.log")
        steps[group, xfrac] = steps_of(res)
        assert len(logs[group, xfrac]) == 100
    compare_logs(logs[64, 0.01], logs[1, 0.001], 1e-3)
    compare_logs(logs[1, 0.01], logs[1, 0.001], 1e-3)
    assert steps[64, 0.01] < steps[1, 0.01], steps


def cluster_deck(group: int, xfrac: float) -> str:
    """The cluster scene of test_integrate (four chains of five spheres, R 3-8 um, vdW,
    lubrication, gravity, deposit freeze) split in y on 2 ranks (each chain on one rank), run
    until every sphere has deposited."""
    return (header("f p p", skin=2e-6, extra="processors 1 * 1") + pair_lines(vdw=True)
            + "timestep 1e-4\n" + cluster_fixes(xfrac=xfrac, extra=f"substep_group {group}")
            + "variable nrest equal f_int[11]\n"
            + "fix done all halt 1 v_nrest >= 20 error continue\n"
            + thermo_lines(100000) + "run 1000000\n")


def test_groups_one_and_two_ranks_agree(workdir):
    """Each chain is a group on one rank: 1 and 2 ranks give the same deposition times to
    1e-10 relative, in far fewer global steps than without groups; groups and global steps
    both converge to the global steps at xfrac 5e-4 (within 3e-2 at xfrac 5e-3: the chains'
    captures and slides are sensitive to the step sequence)."""
    R, X = cluster_scene()
    logs, steps = {}, {}
    for group, nprocs, xfrac in ((64, 1, 5e-3), (64, 2, 5e-3), (1, 1, 5e-3), (1, 1, 5e-4)):
        wd = workdir / f"group{group}_np{nprocs}_x{xfrac:g}"
        wd.mkdir(parents=True)
        write_sphere_data(wd / "data.txt", CLUSTER_BOX, R, RHO_P, X, v=np.zeros_like(X))
        res = run(cluster_deck(group, xfrac), wd, nprocs=nprocs)
        key = (group, nprocs, xfrac)
        logs[key] = read_deposition_log(wd / "dep.log")
        steps[key] = steps_of(res)
        assert len(logs[key]) == len(R)
    compare_logs(logs[64, 2, 5e-3], logs[64, 1, 5e-3], 1e-10)
    assert steps[64, 2, 5e-3] == steps[64, 1, 5e-3]
    assert 10 * steps[64, 1, 5e-3] < steps[1, 1, 5e-3], steps
    for key in ((64, 1, 5e-3), (1, 1, 5e-3)):
        compare_logs(logs[key], logs[1, 1, 5e-4], 3e-2)


@pytest.mark.parametrize("value", ["0", "1.5", "-2", "many"])
def test_bad_substep_group_is_an_error(value, workdir):
    deck = paper_deck(1).replace("substep_group 1", f"substep_group {value}")
    res = run_lammps(deck, workdir, args=("-var", "maxsteps", "1"), timeout=60, check=False)
    assert res.returncode != 0 or res.error_lines
    assert any("substep_group" in line for line in res.error_lines), res.error_lines
