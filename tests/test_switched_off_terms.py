"""fix epd/integrate leaves out what a scene switches off (issue 9): without pair_style epd/vdw
it skips the surface-force lookups, the capture loop and the adhesion of the contacts. That
shortcut must give the trajectory of the full path with a van der Waals force of zero strength
(epd/vdw present with A_H = 0, every term evaluated): a 60-step run of 343 polydisperse
particles with lubrication, electrode and contacts, fixed and adaptive step, to 1e-12 relative
(the lubrication solve is the same; only zeros are added in the full path).
"""

from __future__ import annotations

import numpy as np
import pytest

from lammps_runner import read_dump, run_lammps, write_sphere_data

N_SIDE, SPACING = 7, 16e-6          # 343 spheres on a jittered lattice, radii 2-6 um
MU, HMIN, DT, NSTEPS = 1e-3, 4e-10, 2e-5, 60
RTOL = 1e-12
GRANULAR = ("granular hertz/material 1e8 0.5 0.3 tangential linear_history 10.0 1.0 0.3 "
            "damping tsuji")


def configuration(seed=5):
    rng = np.random.default_rng(seed)
    g = (np.arange(N_SIDE) + 0.5) * SPACING
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    x += rng.uniform(-1e-6, 1e-6, x.shape)
    x[:, 0] += 10e-6    # the electrode plane x = 0 a little below the first layer
    return x, rng.uniform(2e-6, 6e-6, len(x))


def deck(vdw: str | None, adapt: bool) -> str:
    styles = f"granular epd/lubricate {MU} cutoff 1.0 hmin {HMIN}"
    coeffs = [f"pair_coeff * * {GRANULAR}", "pair_coeff * * epd/lubricate"]
    if vdw is not None:
        styles += f" epd/vdw cutoff 1.0 hmin {HMIN}"
        coeffs.append(f"pair_coeff * * epd/vdw {vdw}")
    integ = f"fix integ all epd/integrate deposit freeze hmin {HMIN} log none"
    if adapt:
        integ += " adapt 0.01 1e-9 1e-3"
    return "\n".join([
        "units si", "atom_style sphere", "atom_modify map array", "boundary f p p",
        "comm_modify vel yes", "read_data data.txt", "neighbor 2e-6 bin",
        "neigh_modify every 1 delay 0 check yes", f"timestep {DT}",
        f"pair_style hybrid/overlay {styles}", *coeffs,
        f"fix electrode all wall/gran {GRANULAR} xplane 0.0 NULL",
        "fix epd all epd/field efield 1e4 0 0 zeta -1e-3 viscosity 1e-3 permittivity 78 "
        f"fluid_density 1000 wall xlo 0.0 wall_cutoff 1.0 wall_hmin {HMIN} wall_lubrication yes",
        integ,
        f"dump d all custom {NSTEPS} dump.txt id x y z vx vy vz",
        "dump_modify d format float %.17g sort id", f"run {NSTEPS}", ""])


@pytest.mark.parametrize("adapt", [False, True], ids=["fixed", "adapt"])
def test_no_vdw_matches_zero_strength_vdw(tmp_path, adapt):
    x0, radius = configuration()
    box = ((0.0, N_SIDE * SPACING + 30e-6), (0.0, N_SIDE * SPACING), (0.0, N_SIDE * SPACING))
    frames = {}
    for name, vdw in (("off", None), ("zero", "0.0")):
        work = tmp_path / name
        work.mkdir()
        write_sphere_data(work / "data.txt", box, radius, 2500.0, x0)
        run_lammps(deck(vdw, adapt), work)
        frames[name] = read_dump(work / "dump.txt")[-1]
    off, zero = frames["off"], frames["zero"]
    assert off["timestep"] == zero["timestep"] == NSTEPS
    pos = lambda f: np.column_stack([f["x"], f["y"], f["z"]])    # noqa: E731
    vel = lambda f: np.column_stack([f["vx"], f["vy"], f["vz"]])    # noqa: E731
    moved = np.linalg.norm(pos(zero) - x0, axis=1)
    assert np.min(moved) > 0.0
    err_x = np.linalg.norm(pos(off) - pos(zero), axis=1) / moved
    err_v = np.linalg.norm(vel(off) - vel(zero), axis=1) / np.linalg.norm(vel(zero), axis=1)
    assert np.max(err_x) <= RTOL and np.max(err_v) <= RTOL, (np.max(err_x), np.max(err_v))
