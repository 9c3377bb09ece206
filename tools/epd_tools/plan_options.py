"""Options of `epd plan`: one table (SPECS) drives argparse, the TOML config file and the
validation; the scene defaults are inputs/paper_scene.toml's."""

from __future__ import annotations

import argparse
import dataclasses
import math
import re
import tomllib
from pathlib import Path

from .scene import paper

FACES = ("xlo", "xhi", "ylo", "yhi", "zlo", "zhi")
AXES = ("-x", "+x", "-y", "+y", "-z", "+z")
OPTIONAL_FORCES = ("gravity", "lubrication", "vdw", "double_layer", "brownian", "inertia")
P = paper()


class PlanError(Exception):
    """Bad input: reported as one line, exit code 2."""


@dataclasses.dataclass(frozen=True)
class Spec:
    name: str            # dest; flag is --name with '_' -> '-'
    kind: str            # float, floats, int, choice, choices, flag, path
    default: object
    help: str
    check: str = ""      # pos, nonneg, nonzero, unit (0 < x < 1), posint
    choices: tuple = ()
    nargs: str = "+"


SPECS = (
    # scene physics (paper, section 2.3 and 3.1)
    Spec("efield", "float", P["efield"], "field strength |E| (V/m)", "pos"),
    Spec("zeta", "float", P["zeta"], "zeta potential (V), signed (the paper: -1 mV in section "
         "3.1, |zeta| = 1 mV in section 2.3)", "nonzero"),
    Spec("zeta10", "flag", False, "the paper's second exercise: |zeta| = 10 mV (keeps the sign "
         "of --zeta)"),
    Spec("viscosity", "float", P["viscosity"], "fluid viscosity mu (Pa s)", "pos"),
    Spec("permittivity", "float", P["permittivity"], "relative permittivity eps_r", "pos"),
    Spec("rho_p", "float", P["rho_p"], "particle density (kg/m^3)", "pos"),
    Spec("rho_f", "float", P["rho_f"], "fluid density (kg/m^3)", "nonneg"),
    Spec("hamaker", "float", P["hamaker"], "Hamaker constant A_H (J)", "nonneg"),
    Spec("temperature", "float", P["temperature"], "temperature (K), for the Brownian Peclet number",
         "pos"),
    Spec("gravity", "float", P["gravity"], "gravitational acceleration |g| (m/s^2); 0: no gravity",
         "nonneg"),
    Spec("gravity_axis", "choice", "-z", "direction of gravity in the deck's box",
         choices=AXES),
    Spec("hmin", "float", None, "gap floor of the singular forces = deposition gap (m); "
         "default: the core's 4e-10", "pos"),
    # grid of Table 1
    Spec("radii", "floats", (1e-6, 5e-6, 50e-6), "radii of Table 2 and of the force-ratio "
         "grid (m)", "pos"),
    Spec("debye_lengths", "floats", (0.5e-9, 1e-9), "Debye lengths 1/kappa of the grid (m)",
         "pos"),
    Spec("gaps", "floats", (1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4), "gaps h of the grid (m)",
         "pos"),
    Spec("threshold", "float", 0.01, "a force is needed if its ratio to drag reaches this "
         "somewhere in the scene", "unit"),
    Spec("without", "choices", (), "leave a force out of the deck even if the scene needs it "
         "(e.g. --without gravity, as in the paper's example)", choices=OPTIONAL_FORCES),
    # scene geometry (paper, section 3.1) and the deck
    Spec("natoms", "int", P["natoms"], "number of particles", "posint"),
    Spec("box", "floats", tuple(P["box"]), "box edge (m), one value (cube) or three "
         "(Lx Ly Lz)", "pos"),
    Spec("rmin", "float", P["rmin"], "smallest radius of the scene (m)", "pos"),
    Spec("rmax", "float", P["rmax"], "largest radius of the scene (m)", "pos"),
    Spec("electrode", "choice", P["electrode"], "box face of the electrode (the other two directions "
         "are periodic)", choices=FACES),
    Spec("seed", "int", P["seed"], "random seed of the deck's initial positions", "posint"),
    Spec("xfrac", "float", 0.05, "accuracy of fix epd/integrate adapt (fraction of R or gap "
         "per step)", "unit"),
    Spec("deck", "path", None, "write a LAMMPS deck of the scene with only the needed forces"),
    Spec("json", "flag", False, "print everything as one JSON object (SI units)"),
)
SPEC_BY_NAME = {s.name: s for s in SPECS}
CONFIG_KEYS = tuple(s.name for s in SPECS if s.name not in ("json",))


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The --config option and one option per Spec."""
    p.add_argument("--config", metavar="FILE", help="TOML file of the options below, keys as "
                   "the long options with '_' or '-' (inputs/paper_scene.toml is one); "
                   "command-line flags win")
    for s in SPECS:
        flag = "--" + s.name.replace("_", "-")
        kw = dict(dest=s.name, default=None, help=s.help + _default_text(s))
        if s.kind == "flag":
            p.add_argument(flag, action="store_true", **kw)
        elif s.kind == "floats":
            p.add_argument(flag, type=_float, nargs="+", metavar="X", **kw)
        elif s.kind == "choices":
            p.add_argument(flag, nargs="+", choices=s.choices, **kw)
        elif s.kind == "choice":
            p.add_argument(flag, choices=s.choices, **kw)
        elif s.kind == "int":
            p.add_argument(flag, type=int, metavar="N", **kw)
        elif s.kind == "path":
            p.add_argument(flag, metavar="FILE", **kw)
        else:
            p.add_argument(flag, type=_float, metavar="X", **kw)
    # Let values that start with '-' through as values: scientific notation (--zeta -1e-3; plain
    # argparse only knows -1 and -0.5) and the axis names (--gravity-axis -z).  No option of this
    # parser looks like either.
    p._negative_number_matcher = re.compile(
        r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-[xyz]$")


def _default_text(s: Spec) -> str:
    if s.default in (None, False, ()):
        return ""
    if isinstance(s.default, tuple):
        return " (default: " + " ".join(f"{v:g}" for v in s.default) + ")"
    return f" (default: {s.default:g})" if isinstance(s.default, float) else \
        f" (default: {s.default})"


def _float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return value


def load_config(path_text: str) -> dict:
    """Options from a TOML file, keys normalised to the option names ("hmin" of the paper's
    scene file is the core's gap floor, the default)."""
    path = Path(path_text)
    if not path.is_file():
        raise PlanError(f"config file not found: {path}")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as err:
        raise PlanError(f"cannot read config file {path}: {err}") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise PlanError(f"{path}: invalid TOML: {err}") from None
    out = {}
    for key, value in raw.items():
        name = str(key).replace("-", "_")
        if name not in CONFIG_KEYS:
            raise PlanError(f"{path}: unknown key {key!r} (known: {', '.join(CONFIG_KEYS)})")
        out[name] = _coerce(SPEC_BY_NAME[name], value, f"{path}: {key}")
    return out


def _coerce(s: Spec, value, where: str):
    def number(v):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise PlanError(f"{where} must be a number, got {v!r}")
        return float(v)

    if s.kind == "float":
        return number(value)
    if s.kind == "floats":
        values = value if isinstance(value, list) else [value]
        if not values:
            raise PlanError(f"{where} must not be empty")
        return [number(v) for v in values]
    if s.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise PlanError(f"{where} must be an integer, got {value!r}")
        return value
    if s.kind == "flag":
        if not isinstance(value, bool):
            raise PlanError(f"{where} must be true or false, got {value!r}")
        return value
    if s.kind == "choice":
        if value not in s.choices:
            raise PlanError(f"{where} must be one of {', '.join(s.choices)}, got {value!r}")
        return value
    if s.kind == "choices":
        values = value if isinstance(value, list) else [value]
        for v in values:
            if v not in s.choices:
                raise PlanError(f"{where} must be among {', '.join(s.choices)}, got {v!r}")
        return list(values)
    if s.kind == "path":
        if not isinstance(value, str) or not value:
            raise PlanError(f"{where} must be a file name")
        return value
    raise AssertionError(s.kind)


def settings_from(args: argparse.Namespace) -> dict:
    config = load_config(args.config) if getattr(args, "config", None) else {}
    opts = {}
    for s in SPECS:
        cli = getattr(args, s.name, None)
        value = cli if cli is not None else config.get(s.name, s.default)
        opts[s.name] = list(value) if isinstance(value, tuple) else value
    _validate(opts)
    if opts["zeta10"]:
        opts["zeta"] = math.copysign(10e-3, opts["zeta"])
    if opts["hmin"] is None:
        from . import core
        opts["hmin"] = core.default_gap_floor()
    opts["without"] = sorted(set(opts["without"]))
    return opts


def _validate(opts: dict) -> None:
    def fail(name, rule, value):
        flag = "--" + name.replace("_", "-")
        raise PlanError(f"{flag} must be {rule}, got {value!r}")

    for s in SPECS:
        value = opts[s.name]
        if value is None or not s.check:
            continue
        values = value if isinstance(value, list) else [value]
        for v in values:
            if s.check == "pos" and not v > 0:
                fail(s.name, "> 0", v)
            if s.check == "nonneg" and not v >= 0:
                fail(s.name, ">= 0", v)
            if s.check == "nonzero" and v == 0:
                fail(s.name, "non-zero (its sign is the particles' charge sign)", v)
            if s.check == "unit" and not 0 < v < 1:
                fail(s.name, "in (0, 1)", v)
            if s.check == "posint" and not v >= 1:
                fail(s.name, "a positive integer", v)
    if len(opts["box"]) not in (1, 3):
        raise PlanError(f"--box takes one value (cube) or three (Lx Ly Lz), got {opts['box']}")
    if opts["rmin"] > opts["rmax"]:
        raise PlanError(f"--rmin ({opts['rmin']:g}) must not exceed --rmax ({opts['rmax']:g})")
