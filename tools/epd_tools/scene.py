"""The paper's scene: inputs/paper_scene.toml, the one definition of its parameters.

The tools read it through paper(): the defaults of `epd plan` and of core.Scene (hence
`epd analyze`, `epd report`, `epd ablate`, `epd paper`).  The decks in inputs/ repeat the values as
LAMMPS index variables (LAMMPS reads no TOML); DECK_VARIABLES maps their names to the keys here,
and tests/test_scene.py checks every deck against this file.
"""

from __future__ import annotations

import functools
import tomllib
from pathlib import Path

SCENE_FILE = Path(__file__).resolve().parents[2] / "inputs" / "paper_scene.toml"

KEYS = ("efield", "zeta", "viscosity", "permittivity", "rho_p", "rho_f", "hamaker",
        "temperature", "gravity", "hmin", "natoms", "box", "rmin", "rmax", "electrode", "seed")

# deck variable -> key of the scene file
DECK_VARIABLES = {
    "mu": "viscosity", "epsr": "permittivity", "zeta": "zeta", "rho_p": "rho_p", "rho_f": "rho_f",
    "AH": "hamaker", "hmin": "hmin", "wall_hmin": "hmin", "seed": "seed", "natoms": "natoms",
    "L": "box", "Rmin": "rmin", "Rmax": "rmax",
}


def deck_value(scene: dict, name: str) -> float:
    """The value that deck variable `name` (DECK_VARIABLES, or Ex) has for this scene."""
    if name == "Ex":
        # |E| towards the electrode at xlo for the sign of zeta (q_eff E_x < 0)
        return -scene["efield"] if scene["zeta"] > 0 else scene["efield"]
    value = scene[DECK_VARIABLES[name]]
    return float(value[0] if isinstance(value, list) else value)


@functools.cache
def _load(path: Path) -> dict:
    with open(path, "rb") as fh:
        values = tomllib.load(fh)
    unknown = sorted(set(values) - set(KEYS))
    missing = sorted(set(KEYS) - set(values))
    if unknown or missing:
        raise ValueError(f"{path}: unknown keys {unknown}, missing keys {missing}")
    return values


def paper(path: Path | None = None) -> dict:
    """The scene's parameters (a fresh copy), keys as the `epd plan` option names."""
    values = _load(Path(path) if path else SCENE_FILE)
    return {k: list(v) if isinstance(v, list) else v for k, v in values.items()}
