"""Scenes and LAMMPS decks of the benchmark harness (bench/run.py).

A scene is a suspension of non-overlapping spheres written as a LAMMPS data file by numpy:
random sequential addition (largest first, cell list, periodic in y and z) in a cube of edge L
whose x range starts at Rmax + 2 um from the electrode plane x = 0. Two families:

- ``poly``: radii uniform in 1-50 um, one atom type (``neighbor bin``);
- ``ratio100``: a bidisperse 1:100 mix, 90 % (by number) R = 0.5 um (type 1) and 10 % R = 50 um
  (type 2), with ``neighbor multi``.

The volume fraction is that of the insertion cube. Every deck reads the same data file, so
every case of one scene has the same pairs in reach; cut-offs per type pair are those of the
epd styles (maxrad_i + maxrad_j + max(maxrad_i, maxrad_j), cutoff factor 1).
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from lammps_runner import write_sphere_data  # noqa: E402

MU, AH, HMIN, SKIN, DT = 1e-3, 5e-20, 4e-10, 5e-6, 1e-7
MIN_GAP = 1e-7          # smallest surface gap of the generated scenes (m)
X0 = 2e-6               # insertion starts at Rmax + X0 from the electrode


@dataclasses.dataclass(frozen=True)
class Scene:
    family: str      # "poly" or "ratio100"
    phi: float       # volume fraction of the insertion cube
    natoms: int
    seed: int = 1

    @property
    def name(self) -> str:
        return f"{self.family}_phi{self.phi:g}_n{self.natoms}"

    def radii(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        if self.family == "poly":
            return rng.uniform(1e-6, 50e-6, self.natoms), np.ones(self.natoms, dtype=int)
        if self.family == "ratio100":
            types = np.where(rng.random(self.natoms) < 0.1, 2, 1)
            return np.where(types == 2, 50e-6, 0.5e-6), types
        raise ValueError(self.family)


def _rsa(radii: np.ndarray, edge: float, xlo: float, rng: np.random.Generator,
         maxtry: int = 100000) -> np.ndarray:
    """Centres of spheres placed one by one, largest first, at random without overlap (gap >=
    MIN_GAP) in [xlo, xlo + edge] x [0, edge)^2, periodic in y and z."""
    order = np.argsort(-radii)
    x = np.empty((radii.size, 3))
    cell = 2.0 * radii.max() + MIN_GAP
    nc = max(1, int(edge // cell))
    size = edge / nc
    cells: dict[tuple[int, int, int], list[int]] = {}
    for k in order:
        r = radii[k]
        for _ in range(maxtry):
            p = rng.random(3) * edge
            p[0] = xlo + r + (edge - 2.0 * r) * rng.random()
            c = (p // size).astype(int).clip(0, nc - 1)
            cand = []
            for dx in (-1, 0, 1):
                cx = c[0] + dx
                if cx < 0 or cx >= nc:
                    continue
                for dy in (-1, 0, 1):
                    for dz in (-1, 0, 1):
                        cand += cells.get((cx, (c[1] + dy) % nc, (c[2] + dz) % nc), ())
            if cand:
                d = x[cand] - p
                d[:, 1:] -= edge * np.round(d[:, 1:] / edge)
                if np.any(np.einsum("ij,ij->i", d, d) < (radii[cand] + r + MIN_GAP) ** 2):
                    continue
            x[k] = p
            cells.setdefault(tuple(c), []).append(k)
            break
        else:
            raise RuntimeError(f"RSA: no room for sphere {k} (R = {r:g} m) after {maxtry} tries")
    return x


def write_scene(scene: Scene, folder: Path) -> dict:
    """Writes folder/<scene>.data once (cached) and returns the scene's geometry."""
    rng = np.random.default_rng(scene.seed)
    radii, types = scene.radii(rng)
    rmax = radii.max()
    edge = (np.sum(4.0 / 3.0 * math.pi * radii ** 3) / scene.phi) ** (1.0 / 3.0)
    xlo = rmax + X0
    path = folder / f"{scene.name}.data"
    if not path.exists():
        folder.mkdir(parents=True, exist_ok=True)
        x = _rsa(radii, edge, xlo, rng)
        tmp = path.with_suffix(".tmp")
        write_sphere_data(tmp, ((0.0, xlo + edge + rmax), (0.0, edge), (0.0, edge)), radii,
                          2500.0, x, types=types, ntypes=int(types.max()))
        tmp.rename(path)
    maxrad = {t: float(radii[types == t].max()) for t in np.unique(types)}
    return dict(data=path, maxrad=maxrad, edge=edge)


# ----------------------------------------------------------------------------------- decks
def _type_pairs(maxrad: dict):
    for i in sorted(maxrad):
        for j in sorted(maxrad):
            if j >= i:
                ri, rj = maxrad[i], maxrad[j]
                yield i, j, ri + rj + max(ri, rj)


def _header(geo: dict, newton: str, multi: bool) -> str:
    return f"""units si
atom_style sphere
dimension 3
boundary f p p
newton {newton}
comm_modify vel yes
read_data {Path(geo["data"]).resolve()}
neighbor {SKIN} {'multi' if multi else 'bin'}
neigh_modify every 1 delay 0 check yes
timestep {DT}
"""


GRANULAR = ("granular hertz/material 1e8 0.5 0.3 tangential linear_history 10.0 1.0 0.3 "
            "damping tsuji")
FIELD = "efield 100 0 0 zeta -1e-3 viscosity 1e-3 permittivity 78 fluid_density 1000"

# The full EPD step and the variants with one term switched off (or, for the terms the
# paper scene leaves off, on): fields lub, vdw, wall, gravity, brownian.
FULL = dict(lub=True, vdw=True, wall=True, gravity=False, brownian=False)
VARIANTS = {
    "full": FULL,
    "full_nolub": {**FULL, "lub": False},
    "full_novdw": {**FULL, "vdw": False},
    "full_nowall": {**FULL, "wall": False},
    "full_gravity": {**FULL, "gravity": True},
    "full_brownian": {**FULL, "brownian": True},
    "full_min": dict(lub=False, vdw=False, wall=False, gravity=False, brownian=False),
}

# What each case times (the letters of issue 9).
CASES = {
    "lj": "(a) pair_style lj/cut at the reach of the epd styles (same pairs), no integrator",
    "lub": "(b) epd/lubricate alone, no integrator",
    "vdw": "(b) epd/vdw alone, no integrator",
    "lubpoly": "(c) lubricate/poly (flagHI 1, flaglog 0, flagfld 0), newton off, no integrator",
    "lub_noff": "(c) epd/lubricate, newton off, no integrator",
    "full": "(d) full EPD step: granular + epd/lubricate + epd/vdw + epd/field + epd/integrate "
            "(fixed dt 1e-7 s)",
    "gran": "(e) granular alone, nve/sphere",
    "full_nolub": "(d) without epd/lubricate and electrode lubrication",
    "full_novdw": "(d) without epd/vdw",
    "full_nowall": "(d) without electrode (no wall/gran, no epd/field wall)",
    "full_gravity": "(d) with gravity + buoyancy on",
    "full_brownian": "(d) with Brownian motion (298 K)",
    "full_min": "(d) with lubrication, vdW, wall all off (granular + field + integrate)",
}


def deck(case: str, geo: dict, multi: bool, nsteps: int) -> str:
    """The deck of one case on one scene."""
    pairs = list(_type_pairs(geo["maxrad"]))
    cutmax = max(c for _, _, c in pairs)
    newton = "off" if case in ("lubpoly", "lub_noff") else "on"
    out = [_header(geo, newton, multi)]
    if case == "lj":
        out.append(f"pair_style lj/cut {cutmax:.17g}")
        out += [f"pair_coeff {i} {j} 1e-30 1e-6 {c:.17g}" for i, j, c in pairs]
    elif case in ("lub", "lub_noff"):
        out += [f"pair_style epd/lubricate {MU} cutoff 1.0 hmin {HMIN}", "pair_coeff * *"]
    elif case == "vdw":
        out += [f"pair_style epd/vdw cutoff 1.0 hmin {HMIN}", f"pair_coeff * * {AH}"]
    elif case == "lubpoly":
        out.append(f"pair_style lubricate/poly {MU} 0 0 1e-12 {cutmax:.17g} 1 0")
        out += [f"pair_coeff {i} {j} 1e-12 {c:.17g}" for i, j, c in pairs]
    elif case == "gran":
        out += [f"pair_style {GRANULAR.split()[0]}", f"pair_coeff * * {' '.join(GRANULAR.split()[1:])}"]
    elif case in VARIANTS:
        v = VARIANTS[case]
        styles = ["granular"]
        if v["lub"]:
            styles.append(f"epd/lubricate {MU} cutoff 1.0 hmin {HMIN}")
        if v["vdw"]:
            styles.append(f"epd/vdw cutoff 1.0 hmin {HMIN}")
        out.append("pair_style hybrid/overlay " + " ".join(styles))
        out.append(f"pair_coeff * * {GRANULAR}")
        if v["lub"]:
            out.append("pair_coeff * * epd/lubricate")
        if v["vdw"]:
            out.append(f"pair_coeff * * epd/vdw {AH}")
        field = FIELD
        if v["wall"]:
            out.append(f"fix electrode all wall/gran {GRANULAR} xplane 0.0 NULL")
            field += (f" wall xlo 0.0 wall_cutoff 1.0 wall_hmin {HMIN} "
                      f"wall_lubrication {'yes' if v['lub'] else 'no'}")
        if v["gravity"]:
            field += " gravity -9.81 0 0"
        out.append(f"fix epd all epd/field {field}")
        integ = f"fix integ all epd/integrate deposit freeze hmin {HMIN} log none"
        if v["brownian"]:
            integ += " temperature 298 seed 4711"
        out.append(integ)
    else:
        raise ValueError(case)
    if case == "gran":    # the pair-only cases (a)-(c) move nothing: forces only
        out.append("fix nve all nve/sphere")
    # `run 0` after the timed run: its setup reports the memory that run allocated (bench/run.py)
    out += [f"thermo {nsteps}", "timer full", f"run {nsteps}", "run 0"]
    return "\n".join(out) + "\n"
