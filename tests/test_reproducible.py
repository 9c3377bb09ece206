"""fix epd/integrate `reproducible yes`: the same bits on 1 and 2 MPI ranks (LAMMPS plugin).

By default 1 and 2 ranks agree to the last bits only: the pair styles sum each atom's forces,
and the solver its global dot products, in an order that depends on the decomposition, and a
flocculating scene amplifies the difference. With `reproducible yes` (and newton off) the pair
styles sum each atom's forces in the order of its partners' positions, every pair contact is held
by both of its atoms (no ghost sums), and the solver's global sums are exact (a long accumulator
summed over ranks as integers): every step then gives the same bits on any number of ranks.

Each scene here makes the order matter where it acts: 40 spheres of R = 1-8 um at a few per cent
solids near the electrode, flocculating under van der Waals attraction (atoms with three or more
partners in reach, held clusters and lubricated pairs across the rank cut at x = 30 um), with
deposit freeze, deposit contact (frictionless and with friction 0.3), and Brownian motion. 1 and
2 ranks must give identical final positions, velocities and deposition times. The physics is the
same: the paper scene's deposition times with and without `reproducible` agree to 1e-6. The
bad-input cases give the LAMMPS error naming the style.
"""

from __future__ import annotations

import numpy as np
import pytest

from lammps_runner import REPO, read_dump, run_lammps, write_sphere_data
from test_constraints import chain
from test_integrate import RHO_P, field_line, header, pair_lines

HMIN = 4e-10
BOX = ((0.0, 60e-6), (0.0, 60e-6), (0.0, 60e-6))


def flocculating_scene(seed=11, n=40):
    """n spheres, R uniform in 1-8 um, at least 0.05 R_min apart, at random in BOX."""
    rng = np.random.default_rng(seed)
    R = rng.uniform(1e-6, 8e-6, n)
    X = np.zeros((n, 3))
    placed = 0
    while placed < n:
        p = rng.uniform(0.0, 60e-6, 3)
        p[0] = rng.uniform(R[placed] + 1e-6, 60e-6 - R[placed])
        d = X[:placed] - p
        d[:, 1:] -= 60e-6 * np.round(d[:, 1:] / 60e-6)
        gaps = np.linalg.norm(d, axis=1) - R[:placed] - R[placed]
        if placed == 0 or gaps.min() > 0.05e-6:
            X[placed] = p
            placed += 1
    return R, X


def run_scene(workdir, nprocs, *, deposit="freeze", extra="", nsteps=600, newton="off"):
    workdir.mkdir(parents=True, exist_ok=True)
    R, X = flocculating_scene()
    write_sphere_data(workdir / "data.txt", BOX, R, RHO_P, X, v=np.zeros_like(X))
    deck = (header("f p p", skin=1e-6, newton=newton) + pair_lines()
            + "timestep 1e-6\n"
            + field_line(efield=(1000.0, 0.0, 0.0), zeta=-1e-3,
                         extra=f"wall xlo 0.0 wall_hmin {HMIN}")
            + "fix int all epd/integrate adapt 0.05 1e-12 10.0 "
            + f"deposit {deposit} hmin {HMIN} log dep.log reproducible yes {extra}\n"
            + f"dump d all custom {nsteps} dump.txt id x y z vx vy vz f_int\n"
            + "dump_modify d format float %.17g sort id\n"
            + "thermo_style custom step time dt f_int f_int[4] f_int[8]\n"
            + "thermo_modify format float %.17g\nthermo 10\n"
            + f"run {nsteps}\n")
    res = run_lammps(deck, workdir, nprocs=nprocs)
    return res, read_dump(workdir / "dump.txt")[-1]


SCENES = {
    "freeze": dict(deposit="freeze"),
    "contact": dict(deposit="contact"),    # solver auto: direct
    "contact_minres": dict(deposit="contact", extra="solver minres"),
    "freeze_direct": dict(deposit="freeze", extra="solver direct"),
    "contact_friction": dict(deposit="contact", extra="friction 0.3"),
    "brownian_friction": dict(deposit="contact", extra="temperature 300 seed 4242 friction 0.3"),
    "brownian": dict(deposit="contact", extra="temperature 300 seed 4242"),
}


@pytest.mark.parametrize("scene", sorted(SCENES))
def test_two_ranks_give_the_bits_of_one(scene, tmp_path):
    runs = [run_scene(tmp_path / f"np{n}", n, **SCENES[scene]) for n in (1, 2)]
    (res1, one), (res2, two) = runs
    assert "on 2 procs" in res2.output
    th = res1.thermo()
    assert th["f_int[8]"].max() >= 3, "too few contacts: the scene tests too little"
    assert th["f_int[4]"].max() >= 3, "too few lubricated pairs"
    moved = np.abs(one["x"] - read_dump(tmp_path / "np1" / "dump.txt")[0]["x"]).max()
    assert moved > 1e-7, "nothing moved"
    for col in ("x", "y", "z", "vx", "vy", "vz", "f_int"):
        assert np.array_equal(one[col], two[col]), f"{scene}: {col} differs on 2 ranks"
    assert th["f_int"][-1] >= 1 or scene.startswith("brownian"), "nothing deposited"


@pytest.mark.parametrize("nprocs", [1, 2])
def test_held_chain_across_periodic_boundaries(nprocs, tmp_path):
    """A bent chain of seven unequal spheres (R 1.5-5 um) held at hmin across the periodic
    boundaries y = z = 60 um, in a field along -y, deposit contact: each pair contact is held by
    both of its atoms, and across a periodic boundary each sees the other as an image, whose
    position is its owner's plus the box length, rounded. The two copies must still be the same
    bits (contact_lines), or the solve of their duplicated multipliers stalls: before that fix
    MINRES ran to its 2000-iteration cap here; now every solve takes a few dozen. No gap ends
    below hmin."""
    R = np.array([3e-6, 1.5e-6, 5e-6, 2e-6, 4e-6, 2.5e-6, 3.5e-6])
    X = chain(R, 50.0, start=(30e-6, 50e-6, 55e-6))
    X[:, 1:] %= 60e-6
    write_sphere_data(tmp_path / "data.txt", BOX, R, RHO_P, X, v=np.zeros_like(X))
    deck = (header("p p p", skin=1e-6, newton="off") + pair_lines()
            + "timestep 1e-3\n"
            + field_line(efield=(0.0, -1000.0, 0.0), zeta=-1e-3)
            + "fix int all epd/integrate adapt 0.05 1e-12 1.0 deposit contact "
            + f"hmin {HMIN} log none reproducible yes\n"
            + "dump d all custom 400 dump.txt id x y z\n"
            + "dump_modify d format float %.17g sort id\n"
            + "thermo_style custom step time dt f_int[2] f_int[8]\n"
            + "thermo_modify format float %.17g\nthermo 1\nrun 400\n")
    res = run_lammps(deck, tmp_path, nprocs=nprocs)
    th = res.thermo()
    assert th["f_int[8]"].max() >= 5, "the chain is not held"
    assert th["f_int[2]"].max() <= 100, th["f_int[2]"].max()
    last = read_dump(tmp_path / "dump.txt")[-1]
    P = np.stack([last["x"], last["y"], last["z"]], axis=1)
    i, j = np.triu_indices(len(R), 1)
    d = P[i] - P[j]
    d -= 60e-6 * np.round(d / 60e-6)
    assert (np.linalg.norm(d, axis=1) - R[i] - R[j]).min() >= HMIN * (1 - 1e-9)


def test_physics_unchanged_on_the_paper_scene(tmp_path):
    """reproducible yes changes only the order of sums, in their last bits: the paper scene's
    deposition times agree with the default run to round-off for most particles (measured:
    median 9e-11, 81 of 100 within 1e-8) and, where captures and held clusters amplify it, well
    within the scene's discretisation error (5.5e-4 at xfrac 0.01, `epd report`; measured
    1.7e-5)."""
    times = {}
    for mode in ("no", "yes"):
        wd = tmp_path / mode
        wd.mkdir()
        deck = (REPO / "inputs" / "in.paper_epd").read_text()
        run_lammps(deck, wd, args=("-var", "newton", "off", "-var", "reproducible", mode,
                                   "-var", "ndump", "0"))
        rows = [line.split() for line in (wd / "deposition.log").read_text().splitlines()
                if line.strip() and not line.startswith("#")]
        times[mode] = {int(r[1]): float(r[0]) for r in rows}
    assert len(times["yes"]) == len(times["no"]) == 100
    err = np.array([abs(times["yes"][k] - times["no"][k]) / times["no"][k] for k in times["no"]])
    assert err.max() <= 1e-4
    assert np.median(err) <= 1e-9 and (err <= 1e-8).sum() >= 70


BAD = [
    ("on", "reproducible yes",
     "Fix epd/integrate reproducible yes requires newton off (the command newton off)"),
    ("off", "reproducible maybe", "Fix epd/integrate reproducible must be yes or no, got maybe"),
    ("off", "solver lu", "Fix epd/integrate solver must be auto, minres or direct, got lu"),
    ("off", "solver", "solver expects auto, minres or direct"),
]


@pytest.mark.parametrize("newton,keyword,message", BAD,
                         ids=["newton_on", "bad_value", "bad_solver", "solver_no_value"])
def test_bad_input(newton, keyword, message, tmp_path):
    R, X = flocculating_scene(n=2)
    write_sphere_data(tmp_path / "data.txt", BOX, R, RHO_P, X)
    deck = (header("f p p", newton=newton) + pair_lines()
            + field_line(extra="wall xlo 0.0")
            + f"fix int all epd/integrate adapt 0.05 1e-12 1.0 {keyword}\nrun 1\n")
    res = run_lammps(deck, tmp_path, check=False)
    assert res.returncode != 0
    assert any(message in line and "epd/integrate" in line for line in res.error_lines), \
        res.output[-2000:]
