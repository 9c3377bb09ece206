"""Run small LAMMPS decks for the tests and read back full-precision results.

Decks run through `.venv/bin/lmp` (the wheel's wrapper, which puts the EPD plugin on
LAMMPS_PLUGIN_PATH) in a fresh working directory, serially or under the mpich wheel's
`mpiexec`. Per-atom data come from `dump custom` files written with `%.17g` and sorted by id;
thermo data from the log via `lammps.formats.LogFile`.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
from pathlib import Path

import numpy as np
from lammps.formats import LogFile

REPO = Path(__file__).resolve().parents[1]
VENV_BIN = REPO / ".venv" / "bin"
LMP = VENV_BIN / "lmp"
MPIEXEC = VENV_BIN / "mpiexec"
PLUGIN = REPO / "build" / "epdplugin.so"


# One 1-um sphere in a 100 um box: the smallest deck that exercises the styles.
ONE_SPHERE = """units si
atom_style sphere
region box block 0 1e-4 0 1e-4 0 1e-4
create_box 1 box
create_atoms 1 single 5e-5 5e-5 5e-5
set atom * diameter 2e-6 density 2500
comm_modify vel yes
neighbor 1e-6 bin
"""


@dataclasses.dataclass
class LammpsResult:
    returncode: int
    output: str  # stdout + stderr
    log: Path
    workdir: Path

    @property
    def error_lines(self) -> list[str]:
        return [line for line in self.output.splitlines() if "ERROR" in line]

    def thermo(self, run: int = -1) -> dict[str, np.ndarray]:
        """Thermo columns of one run in the log, as float arrays."""
        return self.thermo_runs()[run]

    def thermo_runs(self) -> list[dict[str, np.ndarray]]:
        """Thermo columns of every run in the log."""
        return [{k: np.asarray(v, dtype=float) for k, v in run.items()}
                for run in LogFile(str(self.log)).runs]


def run_lammps(deck: str, workdir: Path, nprocs: int = 1, timeout: float = 300,
               args: tuple[str, ...] = (), check: bool = True,
               launcher: tuple[str, ...] = ()) -> LammpsResult:
    """Write `deck` to workdir/in.test and run it; with check=True a failed run raises.
    `launcher` is put in front of the command (e.g. /usr/bin/time -v -o FILE)."""
    workdir.mkdir(parents=True, exist_ok=True)
    (workdir / "in.test").write_text(deck)
    cmd = [str(LMP), "-in", "in.test", "-log", "log.lammps", "-echo", "screen", *args]
    if nprocs > 1:
        cmd = [str(MPIEXEC), "-n", str(nprocs), *cmd]
    cmd = [*launcher, *cmd]
    env = dict(os.environ)
    env.setdefault("OMP_NUM_THREADS", "1")
    proc = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, timeout=timeout,
                          env=env, stdin=subprocess.DEVNULL)
    result = LammpsResult(proc.returncode, proc.stdout + proc.stderr, workdir / "log.lammps",
                          workdir)
    if check and proc.returncode != 0:
        raise RuntimeError(f"LAMMPS failed (rc={proc.returncode}) in {workdir}:\n"
                           + "\n".join(result.output.splitlines()[-40:]))
    return result


def read_dump(path: Path) -> list[dict[str, np.ndarray]]:
    """All frames of a `dump custom` text file: one dict of columns per frame.

    MDAnalysis is not used here on purpose: it stores coordinates as float32, and these tests
    compare per-atom numbers to 1e-10 relative.
    """
    frames = []
    lines = Path(path).read_text().splitlines()
    k = 0
    while k < len(lines):
        if not lines[k].startswith("ITEM: TIMESTEP"):
            k += 1
            continue
        natoms = int(lines[k + 3])
        header = lines[k + 8].split()[2:]
        rows = [line.split() for line in lines[k + 9:k + 9 + natoms]]
        data = np.array(rows, dtype=float).reshape(natoms, len(header))
        frame = {name: data[:, col] for col, name in enumerate(header)}
        frame["timestep"] = int(lines[k + 1])
        frames.append(frame)
        k += 9 + natoms
    return frames


def write_sphere_data(path: Path, box: tuple[tuple[float, float], ...], radius, density, x,
                      v=None, types=None, ntypes: int | None = None) -> None:
    """A data file for `atom_style sphere` with given radii, densities, positions, velocities."""
    radius = np.asarray(radius, dtype=float)
    n = radius.size
    x = np.asarray(x, dtype=float).reshape(n, 3)
    density = np.broadcast_to(np.asarray(density, dtype=float), (n,))
    types = np.ones(n, dtype=int) if types is None else np.asarray(types, dtype=int)
    ntypes = int(types.max()) if ntypes is None else ntypes
    out = ["EPD test data", "", f"{n} atoms", f"{ntypes} atom types", ""]
    for (lo, hi), name in zip(box, "xyz"):
        out.append(f"{lo:.17g} {hi:.17g} {name}lo {name}hi")
    out += ["", "Atoms # sphere", ""]
    for i in range(n):
        out.append(f"{i + 1} {types[i]} {2 * radius[i]:.17g} {density[i]:.17g} "
                   f"{x[i, 0]:.17g} {x[i, 1]:.17g} {x[i, 2]:.17g}")
    if v is not None:
        v = np.asarray(v, dtype=float).reshape(n, 3)
        out += ["", "Velocities", ""]
        for i in range(n):
            out.append(f"{i + 1} {v[i, 0]:.17g} {v[i, 1]:.17g} {v[i, 2]:.17g} 0 0 0")
    Path(path).write_text("\n".join(out) + "\n")
