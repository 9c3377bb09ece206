"""`epd plan`: the scene planner (section 2.3 of Lavrov's EPD-DEM paper, Tables 1 and 2).

From a scene's parameters (command-line flags and/or a small TOML or YAML file; with no
arguments: the paper's parameters) it prints

* the terminal velocity v_inf (Eq 3; Eq 4 per radius and Debye length) and the effective
  charge q_eff (Eq 7; Eq 6),
* per radius: the speed-up time tau0 (Eq 25, Table 2), the Brownian Peclet number, the
  gravity/field ratio xi5, the Stokes number and the deposition time,
* the force ratios xi1..xi6 (Table 1, Eq 14) and the electrode lubrication ratio R/h (Eq 19)
  over a grid of radius x Debye length x gap (default 3 x 2 x 6 = 36 combinations, see below),
* the recommended cut-offs (Eqs 20, 21), the time-step bounds of the explicit scheme and the
  settings of fix epd/integrate,
* which forces the scene needs, with the reason for each,

as tables, or with --json as one JSON object (SI units).  With --deck FILE it also writes a
LAMMPS deck of the scene that contains only the forces the scene needs.

Every physics number comes from the C++ core (build/libepdcore.so through epd_tools.core), the
same code as the LAMMPS styles; this module only combines them (minima, maxima, ratios, step
counts).

Default grid (the paper says "36 combinations of the particle radius, Debye length and gap"
without listing them): R in {1, 5, 50} um (the radii of Table 2, spanning the example's
1-50 um) x Debye length in {0.5, 1} nm (cement pore solutions, kappa R = 1e3..1e5 as in the
paper's introduction; 10 nm would give kappa R = 100 at 1 um) x gap in {1 nm, 10 nm, 100 nm,
1 um, 10 um, 100 um}.  Override with --radii, --debye-lengths, --gaps.

Force criterion: a force is needed when its ratio to the Stokes drag at v_inf reaches
--threshold somewhere in the scene's range (radii Rmin..Rmax of the scene, the grid's Debye
lengths, gaps from the gap floor hmin up to the cut-off of Eq 20/21).  Brownian motion: the
ratio of the Brownian force scale kT/R to the drag is 1/Pe.  Inertia: the Stokes number
v_inf tau0/R (stopping distance over radius) and tau0 over the deposition time.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import re
import shlex
import sys
import textwrap
import tomllib
from pathlib import Path

import numpy as np

PAPER = ("A. Lavrov, Discrete-element model of electrophoretic deposition in systems with small "
         "Debye length (equation and table numbers)")

FACES = ("xlo", "xhi", "ylo", "yhi", "zlo", "zhi")
AXES = ("-x", "+x", "-y", "+y", "-z", "+z")
OPTIONAL_FORCES = ("gravity", "lubrication", "vdw", "double_layer", "brownian", "inertia")


class PlanError(Exception):
    """Bad input: reported as one line, exit code 2."""


# ------------------------------------------------------------------------------------------
# Options: one table drives argparse, the config file and validation.
# ------------------------------------------------------------------------------------------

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
    Spec("efield", "float", 100.0, "field strength |E| (V/m); paper 100", "pos"),
    Spec("zeta", "float", -1e-3, "zeta potential (V), signed; paper -1 mV (section 3.1), "
         "|zeta| = 1 mV in section 2.3", "nonzero"),
    Spec("zeta10", "flag", False, "the paper's second exercise: |zeta| = 10 mV (keeps the sign "
         "of --zeta)"),
    Spec("viscosity", "float", 1e-3, "fluid viscosity mu (Pa s); paper 1 cP", "pos"),
    Spec("permittivity", "float", 78.0, "relative permittivity eps_r; paper 78", "pos"),
    Spec("rho_p", "float", 2500.0, "particle density (kg/m^3); paper 2500", "pos"),
    Spec("rho_f", "float", 1000.0, "fluid density (kg/m^3); paper 1000", "nonneg"),
    Spec("hamaker", "float", 5e-20, "Hamaker constant A_H (J); paper 5e-20", "nonneg"),
    Spec("temperature", "float", 298.15, "temperature (K), for the Brownian Peclet number",
         "pos"),
    Spec("gravity", "float", 9.81, "gravitational acceleration |g| (m/s^2); 0: no gravity",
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
    Spec("natoms", "int", 100, "number of particles; paper 100", "posint"),
    Spec("box", "floats", (1e-3,), "box edge (m), one value (cube) or three (Lx Ly Lz); "
         "paper 1 mm", "pos"),
    Spec("rmin", "float", 1e-6, "smallest radius of the scene (m); paper 1 um", "pos"),
    Spec("rmax", "float", 50e-6, "largest radius of the scene (m); paper 50 um", "pos"),
    Spec("electrode", "choice", "xlo", "box face of the electrode (the other two directions "
         "are periodic)", choices=FACES),
    Spec("seed", "int", 20250722, "random seed of the deck's initial positions", "posint"),
    Spec("xfrac", "float", 0.05, "accuracy of fix epd/integrate adapt (fraction of R or gap "
         "per step)", "unit"),
    Spec("deck", "path", None, "write a LAMMPS deck of the scene with only the needed forces"),
    Spec("json", "flag", False, "print everything as one JSON object (SI units)"),
)
SPEC_BY_NAME = {s.name: s for s in SPECS}
CONFIG_KEYS = tuple(s.name for s in SPECS if s.name not in ("json",))


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "plan", help="plan a scene: scales, force ratios, needed forces, time steps, deck",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", metavar="FILE", help="TOML (.toml) or YAML (.yaml, .yml; flat "
                   "key: value subset) file of the options below, keys as the long options "
                   "with '_' or '-'; command-line flags win")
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
    p.set_defaults(func=cmd_plan)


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


# ------------------------------------------------------------------------------------------
# Config files
# ------------------------------------------------------------------------------------------

def _parse_yaml_scalar(text: str):
    text = text.strip()
    if len(text) >= 2 and text[0] == text[-1] and text[0] in "'\"":
        return text[1:-1]
    low = text.lower()
    if low in ("true", "yes", "on"):
        return True
    if low in ("false", "no", "off"):
        return False
    if low in ("null", "~", ""):
        return None
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def _strip_comment(line: str) -> str:
    quote = None
    for k, ch in enumerate(line):
        if ch in "'\"":
            quote = None if quote == ch else (quote or ch)
        elif ch == "#" and quote is None and (k == 0 or line[k - 1] in " \t"):
            return line[:k]
    return line


def _load_yaml_subset(text: str, path: Path) -> dict:
    """Flat YAML: `key: value`, values scalars, flow lists [a, b] or block lists (- item)."""
    out: dict = {}
    last = None
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = _strip_comment(raw).rstrip()
        if not line.strip() or line.strip() in ("---", "..."):
            continue
        stripped = line.strip()
        if stripped.startswith("- "):
            if last is None or not isinstance(out.get(last), list):
                raise PlanError(f"{path}:{lineno}: list item outside a list")
            out[last].append(_parse_yaml_scalar(stripped[2:]))
            continue
        if line[0] in " \t" or ":" not in line:
            raise PlanError(f"{path}:{lineno}: expected 'key: value' (only flat YAML is read)")
        key, value = line.split(":", 1)
        key, value = key.strip(), value.strip()
        if value == "":
            out[key] = []
        elif value.startswith("["):
            if not value.endswith("]"):
                raise PlanError(f"{path}:{lineno}: unterminated list")
            inner = value[1:-1].strip()
            out[key] = [_parse_yaml_scalar(v) for v in inner.split(",")] if inner else []
        else:
            out[key] = _parse_yaml_scalar(value)
        last = key
    return out


def load_config(path_text: str) -> dict:
    """Options from a TOML or YAML file, keys normalised to the option names."""
    path = Path(path_text)
    if not path.is_file():
        raise PlanError(f"config file not found: {path}")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as err:
        raise PlanError(f"cannot read config file {path}: {err}") from None
    if path.suffix.lower() in (".yaml", ".yml"):
        raw = _load_yaml_subset(text, path)
    else:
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


# ------------------------------------------------------------------------------------------
# Settings: defaults < config file < command line; validated.
# ------------------------------------------------------------------------------------------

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


# ------------------------------------------------------------------------------------------
# The plan: numbers from the core, combined here
# ------------------------------------------------------------------------------------------

def _scene(opts: dict):
    from . import core
    return core.Scene(efield=opts["efield"], zeta=abs(opts["zeta"]),
                      viscosity=opts["viscosity"], rel_permittivity=opts["permittivity"],
                      particle_density=opts["rho_p"], fluid_density=opts["rho_f"],
                      hamaker=opts["hamaker"], gravity=opts["gravity"],
                      temperature=opts["temperature"])


def _box(opts: dict) -> list[float]:
    b = opts["box"]
    return [b[0]] * 3 if len(b) == 1 else list(b)


def _axis_vector(axis: str) -> np.ndarray:
    v = np.zeros(3)
    v["xyz".index(axis[1])] = -1.0 if axis[0] == "-" else 1.0
    return v


def _electrode_geometry(face: str):
    """(dimension index, unit vector from the box towards the electrode)."""
    dim = "xyz".index(face[0])
    towards = np.zeros(3)
    towards[dim] = -1.0 if face.endswith("lo") else 1.0
    return dim, towards


def _threshold_gap(ratio_of_gap, radius: float, hmin: float, threshold: float):
    """Largest gap in [hmin, 1000 R] where ratio >= threshold (dense scan); None: nowhere;
    inf: still above at 1000 R."""
    gaps = np.logspace(math.log10(hmin), math.log10(1e3 * radius), 3001)
    vals = ratio_of_gap(gaps)
    above = np.nonzero(vals >= threshold)[0]
    if above.size == 0:
        return None
    if above[-1] == gaps.size - 1:
        return math.inf
    return float(gaps[above[-1]])


def make_plan(opts: dict) -> dict:
    from . import core

    sc = _scene(opts)
    thr = opts["threshold"]
    hmin = opts["hmin"]
    without = set(opts["without"])
    notes, warnings = [], []

    radii = np.array(sorted(set(opts["radii"])))
    debye = np.array(sorted(set(opts["debye_lengths"])))
    kappa = 1.0 / debye
    gaps = np.array(sorted(set(opts["gaps"])))
    rmin, rmax = opts["rmin"], opts["rmax"]
    box = _box(opts)
    dim, towards = _electrode_geometry(opts["electrode"])
    travel = box[dim]

    v_inf = core.smoluchowski_speed(sc)

    # ---- per radius (Table 2 and the single-particle numbers) ------------------------------
    # the scene's radii (decisions) and whether gravity goes into the deck (it changes drift)
    scene_r = np.array(sorted({rmin, rmax} | {float(r) for r in radii if rmin <= r <= rmax}))
    xi5_scene = core.force_ratios(sc, scene_r, kappa[0], hmin)[..., 4]
    gravity_on = bool(xi5_scene.max() >= thr) and "gravity" not in without

    def single(rs):
        rs = np.asarray(rs, float)
        tau0 = core.speed_up_time(sc, rs)
        pe = core.brownian_peclet(sc, rs)
        xi = core.force_ratios(sc, rs, kappa[0], hmin)
        xi5 = xi[..., 4]
        # drift of a free particle: v_inf towards the electrode + settling xi5 v_inf along g
        g_hat = _axis_vector(opts["gravity_axis"])
        drift = v_inf * (towards[None, :] + xi5[:, None] * g_hat[None, :])
        approach = drift @ towards                 # speed component towards the electrode
        speed = np.linalg.norm(drift, axis=1)
        if not gravity_on:
            approach = np.full_like(rs, v_inf)
            speed = np.full_like(rs, v_inf)
        with np.errstate(divide="ignore", invalid="ignore"):
            t_dep = np.where(approach > 0,
                             tau0 + (travel + rs * np.log(np.maximum(rs / hmin, 1.0)))
                             / approach, np.inf)
        return dict(tau0=tau0, q7=core.effective_charge(sc, rs), peclet=pe,
                    brownian_ratio=1.0 / pe, diffusion=v_inf * rs / pe, xi1=xi[..., 0],
                    xi5=xi5, stokes=v_inf * tau0 / rs, stopping=v_inf * tau0,
                    approach=approach, speed=speed, t_dep=t_dep)

    per = single(radii)
    per_radius = [dict(radius=float(r), tau0=float(per["tau0"][k]),
                       q_eff_eq7=float(per["q7"][k]), peclet=float(per["peclet"][k]),
                       brownian_to_drag=float(per["brownian_ratio"][k]),
                       diffusion_coefficient=float(per["diffusion"][k]),
                       gravity_field_ratio=float(per["xi5"][k]),
                       settling_speed=float(per["xi5"][k] * v_inf),
                       stokes_number=float(per["stokes"][k]),
                       stopping_distance=float(per["stopping"][k]),
                       deposition_time=float(per["t_dep"][k]))
                  for k, r in enumerate(radii)]

    eq4 = []
    for d, k in zip(debye, kappa):
        v4 = core.terminal_speed(sc, radii, k)
        q6 = core.effective_charge(sc, radii, k)
        for j, r in enumerate(radii):
            eq4.append(dict(radius=float(r), debye_length=float(d), kappa=float(k),
                            kappa_radius=float(k * r), v_inf_eq4=float(v4[j]),
                            eq4_over_eq3=float(v4[j] / v_inf), q_eff_eq6=float(q6[j])))
    kr_min = min(e["kappa_radius"] for e in eq4)
    dev = max(abs(1.0 - e["eq4_over_eq3"]) for e in eq4)
    eq7_note = len(notes)
    notes.append(f"Eq 4 differs from Eq 3 by at most {dev:.2g} over the grid (kappa R >= "
                 f"{kr_min:.3g}); the deck uses Eq 7 (kappa R >> 1), as the paper does.")
    if kr_min < 100:
        warnings.append(f"kappa R = {kr_min:.3g} somewhere on the grid: the small-Debye-length "
                        "approximation (kappa R >> 1) behind Eq 7, Eq 12 and Table 1 is weak.")

    # ---- the grid of Table 1 --------------------------------------------------------------
    R3, K3, H3 = np.meshgrid(radii, kappa, gaps, indexing="ij")
    xi = core.force_ratios(sc, R3, K3, H3)                       # (nR, nK, nH, 6)
    wall = core.wall_lubrication_ratio(R3, H3)
    names = ("xi1", "xi2", "xi3", "xi4", "xi5", "xi6")
    entries = []
    for i, j, k in np.ndindex(R3.shape):
        vals = {n: float(xi[i, j, k, m]) for m, n in enumerate(names)}
        # the largest force (other than the field, which balances the drag)
        largest = max(("xi2", "xi3", "xi4", "xi5", "xi6"), key=lambda n: vals[n])
        entries.append(dict(radius=float(R3[i, j, k]), debye_length=float(debye[j]),
                            kappa=float(K3[i, j, k]), gap=float(H3[i, j, k]),
                            kappa_radius=float(K3[i, j, k] * R3[i, j, k]),
                            within_cutoff=bool(hmin <= H3[i, j, k] <= R3[i, j, k]),
                            **vals, wall_lubrication=float(wall[i, j, k]), largest=largest))

    # ---- scene range for the decisions ------------------------------------------------------
    sgap = np.array(sorted({float(h) for h in gaps if h >= hmin} | {hmin}))
    Rs, Hs = np.meshgrid(scene_r, sgap, indexing="ij")
    near = (Hs >= hmin) & (Hs <= Rs)                            # within the cut-off of Eq 20/21
    xs = core.force_ratios(sc, Rs, kappa[0], Hs)
    ws = core.wall_lubrication_ratio(Rs, Hs)
    Rd, Kd, Hd = np.meshgrid(scene_r, kappa, sgap, indexing="ij")
    xd = core.force_ratios(sc, Rd, Kd, Hd)
    ss = single(scene_r)

    def at_max(values, mask=None, grids=(Rs, Hs), labels=("radius", "gap")):
        v = np.where(mask, values, -np.inf) if mask is not None else values
        idx = np.unravel_index(int(np.argmax(v)), v.shape)
        return float(values[idx]), {lab: float(g[idx]) for lab, g in zip(labels, grids)}

    def fmt_where(where):
        parts = []
        for key, val in where.items():
            if key == "debye_length":
                parts.append(f"1/kappa = {val:.3g} m")
            else:
                parts.append(f"{'R' if key == 'radius' else 'h'} = {val:.3g} m")
        return ", ".join(parts)

    forces = []

    def add(name, needed, style, criterion, value, where, reason, excluded=False):
        if needed and excluded:
            status = "needed, left out (--without)"
            warnings.append(f"{name} is needed ({reason}) but left out of the deck by --without.")
        elif needed:
            status = "included"
        else:
            status = "left out"
        forces.append(dict(name=name, needed=bool(needed), in_deck=status == "included",
                           status=status, style=style, criterion=criterion,
                           max_ratio=None if value is None else float(value),
                           where=where, reason=reason))

    add("drag (Eq 5)", True, "fix epd/field (fix epd/integrate)", "always", 1.0, {},
        "the reference force: every ratio is a force over the Stokes drag at v_inf")
    add("electric field (Eq 2, 7)", True, "fix epd/field efield/zeta", "always",
        float(ss["xi1"].max()), {}, "the driving force; xi1 = 1 by construction of Eq 7")

    xi5max, xi5min = float(ss["xi5"].max()), float(ss["xi5"].min())
    add("gravity + buoyancy (Eq 13)", xi5max >= thr, "fix epd/field gravity",
        f"xi5 >= {thr:g}", xi5max, {"radius": float(scene_r[np.argmax(ss['xi5'])])},
        f"xi5 = {xi5min:.3g} (R = {scene_r[0]:.3g} m) .. {xi5max:.3g} (R = {scene_r[-1]:.3g} m)"
        f" {'>=' if xi5max >= thr else '<'} {thr:g}", excluded="gravity" in without)

    xi4max, w4 = at_max(xs[..., 3], near)
    wmax, ww = at_max(ws, near)
    xi4_edge = core.force_ratios(sc, scene_r, kappa[0], scene_r)[..., 3]
    lub_needed = max(xi4max, wmax) >= thr
    add("lubrication, pair (Eq 17) and electrode (Eq 19)", lub_needed,
        "pair epd/lubricate + fix epd/field wall", f"xi4 = R/4h or R/h >= {thr:g} for "
        "hmin <= h <= R", max(xi4max, wmax), ww,
        f"xi4 up to {xi4max:.3g} and R/h up to {wmax:.3g} at {fmt_where(ww)}; still "
        f"xi4 = {xi4_edge.min():.3g} at the cut-off h = R", excluded="lubrication" in without)

    xi3max, w3 = at_max(xs[..., 2], near)
    add("van der Waals (Eq 16)", xi3max >= thr, "pair epd/vdw", f"xi3 >= {thr:g} for "
        "hmin <= h <= R", xi3max, w3, f"xi3 up to {xi3max:.3g} at {fmt_where(w3)}",
        excluded="vdw" in without)

    grids_d, labels_d = (Rd, Kd, Hd), ("radius", "kappa", "gap")
    xi2max, w2 = at_max(xd[..., 1], None, grids_d, labels_d)
    xi6max, w6 = at_max(xd[..., 5], None, grids_d, labels_d)
    w2 = {"radius": w2["radius"], "debye_length": 1.0 / w2["kappa"], "gap": w2["gap"]}
    w6 = {"radius": w6["radius"], "gap": w6["gap"]}
    add("double layer (Eq 12, Yukawa)", xi2max >= thr, "pair epd/yukawa + fix epd/field kappa",
        f"xi2 >= {thr:g} at any gap >= hmin", xi2max, w2,
        f"xi2 <= {xi2max:.3g} (at {fmt_where(w2)}) {'>=' if xi2max >= thr else '<'} {thr:g}"
        f" at every gap; the unscreened Coulomb bound xi6 (Eq 14) reaches {xi6max:.3g} "
        f"(at {fmt_where(w6)}) but ignores the screening of kappa R >> 1",
        excluded="double_layer" in without)
    if forces[-1]["in_deck"]:
        notes[eq7_note] = (
            f"Eq 4 differs from Eq 3 by at most {dev:.2g} over the grid (kappa R >= "
            f"{kr_min:.3g}); the deck gives fix epd/field the Debye length "
            f"{w2['debye_length']:.3g} m of the double layer (the grid's, where xi2 is largest), "
            "which selects Eq 6 for q_eff (Eq 7 in its kappa R >> 1 limit).")

    br = ss["brownian_ratio"]
    kb = int(np.argmax(br))
    add("Brownian motion", float(br[kb]) >= thr, "fix epd/integrate temperature seed",
        f"1/Pe >= {thr:g} (Brownian force kT/R over drag)", float(br[kb]),
        {"radius": float(scene_r[kb])},
        f"Pe = {ss['peclet'][kb]:.3g} at R = {scene_r[kb]:.3g} m, 1/Pe = {br[kb]:.3g} "
        f"{'>=' if br[kb] >= thr else '<'} {thr:g}", excluded="brownian" in without)

    st = float(ss["stokes"].max())
    finite_t = ss["t_dep"][np.isfinite(ss["t_dep"])]
    t_first = float(finite_t.min()) if finite_t.size else math.inf
    tau_ratio = float(ss["tau0"].max()) / t_first
    inertia_ratio = max(st, tau_ratio)
    add("inertia (particle + added mass, Eq 1, 25)", inertia_ratio >= thr,
        "fix epd/integrate inertia yes|no", f"St = v_inf tau0/R or tau0/t_dep >= {thr:g}",
        inertia_ratio, {"radius": float(scene_r[np.argmax(ss['stokes'])])},
        f"Stokes number v_inf tau0/R <= {st:.3g}, tau0/t_dep <= {tau_ratio:.3g} (tau0 <= "
        f"{ss['tau0'].max():.3g} s, deposition >= {t_first:.3g} s); stopping distance "
        f"v_inf tau0 <= {ss['stopping'].max():.3g} m vs hmin = {hmin:.3g} m",
        excluded="inertia" in without)
    add("direct contact (granular)", True, "pair granular + fix wall/gran",
        "always (safeguard)", None, {}, "safeguard against overshooting of a finite step "
        "(the paper's 'direct mechanical contact force')")

    # ---- cut-offs (Eqs 20, 21) --------------------------------------------------------------
    cut_rows = []
    for r in scene_r:
        at_r = core.force_ratios(sc, r, kappa[0], r)
        cut_rows.append(dict(
            radius=float(r), xi3_at_cutoff=float(at_r[2]), xi4_at_cutoff=float(at_r[3]),
            wall_at_cutoff=float(core.wall_lubrication_ratio(r, r)),
            xi3_threshold_gap=_threshold_gap(
                lambda h: core.force_ratios(sc, r, kappa[0], h)[..., 2], r, hmin, thr),
            xi4_threshold_gap=_threshold_gap(
                lambda h: core.force_ratios(sc, r, kappa[0], h)[..., 3], r, hmin, thr),
            wall_threshold_gap=_threshold_gap(
                lambda h: core.wall_lubrication_ratio(r, h), r, hmin, thr)))
    skin = rmax / 2.0
    cutoffs = dict(pair_rule="h_cutoff = max(Ri, Rj) (Eq 20)", wall_rule="h_cutoff = Ri (Eq 21)",
                   pair_cutoff_factor=1.0, wall_cutoff_factor=1.0, largest_pair_gap=rmax,
                   largest_wall_gap=rmax, neighbor_cutoff=3.0 * rmax, neighbor_skin=skin,
                   per_radius=cut_rows)
    if lub_needed and xi4_edge.min() >= thr:
        notes.append(f"At the cut-off gap h = R of Eq 20 the pair lubrication ratio is still "
                     f"xi4 = {xi4_edge.min():.3g} >= {thr:g}: the paper's cut-off truncates it "
                     f"(it falls below {thr:g} only at h = {1 / (4 * thr):.3g} R); the deck "
                     "keeps the paper's factor 1.0 (variables lubcut, vdwcut, wallcut).")

    # ---- time steps ---------------------------------------------------------------------------
    tau_min = float(ss["tau0"][0])
    dt_tau = tau_min / 10.0
    dt_surf = tau_min * hmin / rmin
    dt_explicit = min(dt_tau, dt_surf)
    t_last = float(ss["t_dep"].max())
    if not math.isfinite(t_last):
        warnings.append("some particles never reach the electrode: gravity pushes them away "
                        "faster than the field drives them (see --gravity-axis).")
    xfrac = opts["xfrac"]
    dtmax_drift = xfrac * float(np.min(scene_r / ss["speed"]))
    dtmax = dtmax_drift
    dtmax_reason = ("xfrac * min R/|drift velocity| (field + settling)" if gravity_on
                    else "xfrac * Rmin/v_inf")
    brownian_in = _force({"forces": forces}, "Brownian")["in_deck"]
    if brownian_in:
        dt_b = float(np.min((xfrac * scene_r) ** 2 / (2.0 * ss["diffusion"])))
        if dt_b < dtmax:
            dtmax, dtmax_reason = dt_b, "(xfrac R)^2/(2D): Brownian step <= xfrac R"
    dtmin = dt_surf
    n_adapt = (t_last / dtmax if math.isfinite(t_last) else math.inf) + \
        opts["natoms"] * math.log(max(rmax / hmin, 1.0)) / xfrac
    if n_adapt > 1e7 and math.isfinite(n_adapt):
        big = [n for n, f in (("gravity", "gravity"), ("brownian", "Brownian"))
               if _force({"forces": forces}, f)["in_deck"]]
        warnings.append(f"the deck needs ~{n_adapt:.2g} adaptive steps (dtmax = {dtmax:.3g} s: "
                        f"{dtmax_reason})" + (f"; --without {' '.join(big)} gives a cheaper "
                                              "scene" if big else ""))
    time_steps = dict(
        explicit=dict(scheme="fix nve/sphere + fix epd/field (the paper's explicit DEM)",
                      tau0_min=tau_min, dt_tau0=dt_tau, dt_surface=dt_surf, dt=dt_explicit,
                      rule="dt <= tau0(Rmin)/10 and dt <= tau0(Rmin) hmin/Rmin near surfaces",
                      deposition_time=t_last, steps=t_last / dt_explicit),
        epd_integrate=dict(xfrac=xfrac, dtmin=dtmin, dtmax=dtmax, dtmax_reason=dtmax_reason,
                           dtmin_reason="tau0(Rmin) hmin/Rmin: faster gap collapses are located "
                           "within the step", steps_estimate=n_adapt,
                           steps_rule="t_dep/dtmax + N ln(Rmax/hmin)/xfrac (upper estimate)"),
        deposition_time_rule="t_dep = tau0 + (L + R ln(R/hmin))/v_approach (Eq 26 and the "
                             "overdamped electrode approach with resistance 6 pi mu R (1+R/h))")

    # ---- conclusions of section 2.3 ------------------------------------------------------------
    smallest = xi[:, :, 0, :]                                   # smallest grid gap
    xi4_small = smallest[..., 3]
    others = {n: smallest[..., m] for m, n in enumerate(names) if n != "xi4"}
    beats = {n: bool(np.all(xi4_small > v)) for n, v in others.items()}
    conclusions = dict(
        double_layer_negligible=bool(xi[..., 1].max() < thr),
        xi2_max_on_grid=float(xi[..., 1].max()),
        xi6_max_on_grid=float(xi[..., 5].max()),
        smallest_gap=float(gaps[0]),
        xi4_min_at_smallest_gap=float(xi4_small.min()),
        lubrication_dominates_drag_at_small_gaps=bool(xi4_small.min() >= 1.0 / thr),
        xi4_exceeds_at_smallest_gap=beats)
    notes.append("xi3 (van der Waals over drag): Table 1 prints 16 A R^5/(3 pi eps0 eps_r zeta "
                 "E h^2 (h+4R)^2 (h+2R)^3), but Eq 10 over the drag 6 pi mu R v_inf (Eq 5, 3) "
                 "gives 16/(9 pi): the core computes the consistent 16/(9 pi), 3x smaller than "
                 "the printed expression.")
    lost = [n for n, b in beats.items() if not b]
    if lost:
        notes.append(f"Section 2.3 says lubrication is the strongest force at small gaps: at the "
                     f"smallest grid gap h = {gaps[0]:.3g} m, xi4 >= {xi4_small.min():.3g} "
                     f"exceeds drag and field by far, but {', '.join(lost)} exceed it at "
                     "some grid points (the 'largest' column): van der Waals grows like 1/h^2, "
                     "lubrication like 1/h, and gravity/field grows like R^2.")
    notes.append("Force ratios are for equal spheres (Table 1); the deck's pair forces use "
                 "Eqs 16-18 for unequal radii.")
    if gravity_on and opts["gravity_axis"][1] != opts["electrode"][0]:
        notes.append(f"Gravity ({opts['gravity_axis']}) is parallel to the electrode: particles "
                     f"settle at up to {xi5max:.3g} v_inf through the periodic box while "
                     "drifting to the electrode; the paper switched gravity off in its example "
                     "(section 3.1): --without gravity reproduces that.")

    scene = {k: opts[k] for k in CONFIG_KEYS if k != "deck"}
    scene["box"] = box
    scene["zeta"] = opts["zeta"]
    return dict(units="SI", reference=PAPER, scene=scene, v_inf=v_inf,
                v_inf_time_per_mm=1e-3 / v_inf, per_radius=per_radius,
                terminal_velocity_eq4=eq4,
                force_ratios=dict(radii=radii.tolist(), debye_lengths=debye.tolist(),
                                  gaps=gaps.tolist(), combinations=len(entries),
                                  ratios="force over Stokes drag at v_inf (Eq 3)",
                                  entries=entries),
                scene_radii=scene_r.tolist(), cutoffs=cutoffs, time_steps=time_steps,
                forces=forces, conclusions=conclusions, notes=notes, warnings=warnings)


# ------------------------------------------------------------------------------------------
# Text output
# ------------------------------------------------------------------------------------------

def _g(x, digits=3) -> str:
    if x is None:
        return "-"
    if isinstance(x, float) and math.isinf(x):
        return "inf"
    return f"{x:.{digits}g}"


def table(headers, rows, indent="  ", left=()) -> str:
    """Plain-text table; columns right-aligned except those listed in `left`."""
    cells = [list(map(str, headers))] + [[str(c) for c in r] for r in rows]
    widths = [max(len(r[k]) for r in cells) for k in range(len(headers))]
    lines = []
    for n, r in enumerate(cells):
        lines.append(indent + "  ".join(c.ljust(w) if k in left else c.rjust(w)
                                        for k, (c, w) in enumerate(zip(r, widths))).rstrip())
        if n == 0:
            lines.append(indent + "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def format_plan(plan: dict) -> str:
    s = plan["scene"]
    out = []
    add = out.append
    add("EPD scene plan (SI units; equation and table numbers of Lavrov's EPD-DEM paper)")
    add("")
    add("Scene")
    add(f"  E = {s['efield']:g} V/m, zeta = {s['zeta']:g} V, mu = {s['viscosity']:g} Pa s, "
        f"eps_r = {s['permittivity']:g}, rho_p = {s['rho_p']:g}, rho_f = {s['rho_f']:g} kg/m^3")
    add(f"  A_H = {s['hamaker']:g} J, T = {s['temperature']:g} K, g = {s['gravity']:g} m/s^2 "
        f"({s['gravity_axis']}), gap floor hmin = {s['hmin']:g} m, threshold = "
        f"{s['threshold']:g}")
    add(f"  box {' x '.join(f'{b:g}' for b in s['box'])} m, electrode {s['electrode']}, "
        f"{s['natoms']} particles, R uniform in [{s['rmin']:g}, {s['rmax']:g}] m")
    add("")
    add(f"Terminal velocity (Eq 3): v_inf = {plan['v_inf']:.4g} m/s "
        f"(1 mm in {plan['v_inf_time_per_mm']:.4g} s = {plan['v_inf_time_per_mm'] / 3600:.3g} h)")
    add("")
    add("Per radius (tau0: Eq 25, Table 2; q_eff: Eq 7; Pe = v_inf R/D; xi5 = gravity/field; "
        "St = v_inf tau0/R)")
    add(table(["R (m)", "tau0 (s)", "q_eff (C)", "Pe", "1/Pe", "xi5", "St", "t_dep (s)"],
              [[_g(p["radius"]), _g(p["tau0"]), _g(p["q_eff_eq7"]), _g(p["peclet"]),
                _g(p["brownian_to_drag"]), _g(p["gravity_field_ratio"]), _g(p["stokes_number"]),
                _g(p["deposition_time"])] for p in plan["per_radius"]]))
    add("")
    add("Eq 4 and Eq 6 per radius and Debye length")
    add(table(["R (m)", "1/kappa (m)", "kappa R", "v_inf' (m/s)", "v_inf'/v_inf",
               "q_eff Eq 6 (C)"],
              [[_g(e["radius"]), _g(e["debye_length"]), _g(e["kappa_radius"]),
                _g(e["v_inf_eq4"], 4), f"{e['eq4_over_eq3']:.5f}", _g(e["q_eff_eq6"])]
               for e in plan["terminal_velocity_eq4"]]))
    add("")
    fr = plan["force_ratios"]
    add(f"Force ratios over drag at v_inf (Table 1, Eq 14; wall = R/h, Eq 19): "
        f"{fr['combinations']} combinations ('*': gap outside [hmin, R], beyond the cut-off)")
    add(table(["R (m)", "1/kappa", "h (m)", "xi1", "xi2", "xi3", "xi4", "xi5", "xi6", "wall",
               "largest"],
              [[_g(e["radius"]), _g(e["debye_length"]),
                _g(e["gap"]) + ("" if e["within_cutoff"] else "*"), _g(e["xi1"]), _g(e["xi2"]),
                _g(e["xi3"]), _g(e["xi4"]), _g(e["xi5"]), _g(e["xi6"]),
                _g(e["wall_lubrication"]), e["largest"]] for e in fr["entries"]], left=(10,)))
    add("")
    c = plan["cutoffs"]
    add(f"Cut-offs: pair {c['pair_rule']}, electrode {c['wall_rule']} -> cutoff factor 1.0; "
        f"largest pair gap {c['largest_pair_gap']:g} m, neighbour cut-off "
        f"3 Rmax = {c['neighbor_cutoff']:g} m, skin {c['neighbor_skin']:g} m")
    add(table(["R (m)", "xi3(h=R)", "xi4(h=R)", "wall(h=R)", "xi3>=thr for h<=", "xi4>=thr for h<=",
               "wall>=thr for h<="],
              [[_g(r["radius"]), _g(r["xi3_at_cutoff"]), _g(r["xi4_at_cutoff"]),
                _g(r["wall_at_cutoff"]), _g(r["xi3_threshold_gap"]),
                _g(r["xi4_threshold_gap"]), _g(r["wall_threshold_gap"])]
               for r in c["per_radius"]]))
    add("")
    t = plan["time_steps"]
    e, a = t["explicit"], t["epd_integrate"]
    add("Time steps")
    add(f"  explicit ({e['scheme']}): dt <= tau0(Rmin)/10 = {e['dt_tau0']:.3g} s; near surfaces "
        f"dt <= tau0(Rmin) hmin/Rmin = {e['dt_surface']:.3g} s")
    add(f"  deposition of the last particle ~ {_g(e['deposition_time'])} s -> "
        f"{_g(e['steps'])} explicit steps")
    add(f"  fix epd/integrate adapt {a['xfrac']:g} {a['dtmin']:.3g} {a['dtmax']:.3g}  "
        f"(dtmax: {a['dtmax_reason']}); ~{_g(a['steps_estimate'], 2)} adaptive steps "
        "(upper estimate)")
    add("")
    add(f"Forces (needed if the ratio to drag reaches {s['threshold']:g} in the scene: R in "
        f"[{s['rmin']:g}, {s['rmax']:g}] m, grid Debye lengths, hmin <= h <= cut-off)")
    add(table(["force", "needed", "deck", "style"],
              [[f["name"], "yes" if f["needed"] else "no", f["status"], f["style"]]
               for f in plan["forces"]], left=(0, 1, 2, 3)))
    for f in plan["forces"]:
        add(f"  - {f['name']}: {f['reason']}")
    add("")
    cc = plan["conclusions"]
    add("Section 2.3 conclusions at these settings")
    add(f"  double-layer repulsion negligible at every grid gap: "
        f"{'yes' if cc['double_layer_negligible'] else 'NO'} (xi2 <= {cc['xi2_max_on_grid']:.3g})")
    add(f"  lubrication dominates drag at the smallest gap h = {cc['smallest_gap']:g} m: "
        f"{'yes' if cc['lubrication_dominates_drag_at_small_gaps'] else 'NO'} "
        f"(xi4 >= {cc['xi4_min_at_smallest_gap']:.3g}); xi4 exceeds there: "
        + ", ".join(f"{n} {'yes' if b else 'not everywhere'}"
                    for n, b in cc["xi4_exceeds_at_smallest_gap"].items()))
    add("")
    add("Notes")
    for n in plan["notes"]:
        add(f"  - {n}")
    if plan["warnings"]:
        add("")
        add("Warnings")
        for w in plan["warnings"]:
            add(f"  - {w}")
    return "\n".join(out)


def _json_safe(obj):
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


# ------------------------------------------------------------------------------------------
# The deck
# ------------------------------------------------------------------------------------------

def _force(plan, prefix):
    return next(f for f in plan["forces"] if f["name"].startswith(prefix))


def make_deck(plan: dict, command: str) -> str:
    s = plan["scene"]
    box = s["box"]
    face = s["electrode"]
    dim = "xyz".index(face[0])
    lo_face = face.endswith("lo")
    ax = "xyz"[dim]
    gravity = _force(plan, "gravity")["in_deck"]
    lub = _force(plan, "lubrication")["in_deck"]
    vdw = _force(plan, "van der Waals")["in_deck"]
    dlayer = _force(plan, "double layer")
    dl = dlayer["in_deck"]
    brown = _force(plan, "Brownian")["in_deck"]
    inertia = _force(plan, "inertia")["in_deck"]
    ts = plan["time_steps"]["epd_integrate"]
    cut = plan["cutoffs"]
    face_code = FACES.index(face) + 1

    # placement region: centres >= Rmax + 2 um from the electrode, >= Rmax from the far face
    rmax, rmin = s["rmax"], s["rmin"]
    lo = (rmax + 2e-6) if lo_face else rmax
    hi = box[dim] - (rmax if lo_face else rmax + 2e-6)
    if not lo < hi:
        raise PlanError(f"the box ({box[dim]:g} m along {ax}) is too short for particles of "
                        f"radius up to {rmax:g} m")
    lateral = [box[k] for k in range(3) if k != dim]
    dover = 2 * rmax + 1e-6
    fill = s["natoms"] * (math.pi / 6.0) * dover ** 3 / ((hi - lo) * lateral[0] * lateral[1])
    if fill > 0.3:
        raise PlanError(f"{s['natoms']} particles do not fit in the box at the deck's "
                        f"insertion spacing 2 Rmax + 1 um (exclusion volume fraction "
                        f"{fill:.2f} > 0.3): enlarge --box or lower --natoms/--rmax")

    g_vec = _axis_vector(s["gravity_axis"])
    d_towards = -1 if lo_face else 1
    forces_out = [f for f in plan["forces"] if not f["in_deck"]]

    L = []

    def w(line: str) -> None:
        """Append a deck line; long comment lines are wrapped."""
        if line.startswith("#") and len(line) > 99:
            body = line[1:].lstrip()
            lead = line[:len(line) - len(body)]
            more = lead + "    " if len(lead) > 2 else lead
            L.extend(textwrap.wrap(body, 99, initial_indent=lead, subsequent_indent=more,
                                   break_on_hyphens=False))
        else:
            L.append(line)

    w("# EPD scene deck written by `epd plan` (Lavrov's EPD-DEM paper; equation numbers).")
    w(f"# Options: {command}")
    w("#")
    w(f"# {s['natoms']} spheres, radii uniform in [{rmin:g}, {rmax:g}] m, placed at random "
      f"without overlap in a {' x '.join(f'{b:g}' for b in box)} m box, are "
      f"driven by a uniform field to the electrode {face} ({ax} = "
      f"{0.0 if lo_face else box[dim]:g}) and deposited there or on deposited particles.")
    w("#")
    w(f"# Forces included (ratio to the Stokes drag at v_inf >= threshold {s['threshold']:g} "
      "somewhere in the scene):")
    for f in plan["forces"]:
        if f["in_deck"]:
            w(f"#   {f['name']}: {f['reason']}")
    w("# Left out:")
    for f in forces_out:
        w(f"#   {f['name']} [{f['status']}]: {f['reason']}")
    w("#")
    w("# Sign: q_eff (Eq 7) has the sign of zeta, so the field force q_eff*E points to the "
      f"electrode when zeta*E_{ax} {'< 0' if lo_face else '> 0'}.  The deck derives E_{ax} from "
      f"|E| and the sign of zeta: with zeta < 0 (the paper's -1 mV) E_{ax} = "
      f"{'+' if lo_face else '-'}|E|, with zeta > 0 E_{ax} = {'-' if lo_face else '+'}|E|.  "
      "(The paper's example writes E = (-100, 0, 0) V/m with zeta = -1 mV, which would push "
      "negative particles away from its left-hand electrode; only |E| enters the scales.)")
    w("#")
    w("# Integration: fix epd/integrate (exponential integrator, implicit drag and lubrication, "
      f"adaptive step) with deposit freeze.  Estimated ~{ts['steps_estimate']:.2g} steps; the "
      f"explicit scheme would need ~{plan['time_steps']['explicit']['steps']:.2g} steps of "
      f"{plan['time_steps']['explicit']['dt']:.3g} s.  The run ends (fix halt) when every "
      "particle is deposited.")
    w("# Every parameter below is an index variable: override with -var NAME VALUE.")
    w("")
    w("# ---------------------------------------------------------------- scene parameters (SI)")

    def var(name, value, comment=""):
        text = value if isinstance(value, str) else repr(float(value))
        line = f"variable        {name:<9s} index {text}"
        if comment:
            line = f"{line:<47s} # {comment}"
        w(line)

    var("seed", str(s["seed"]), "random seed of the initial positions")
    var("natoms", str(s["natoms"]), "number of particles")
    var("Lx", box[0], "box length x (m)")
    var("Ly", box[1], "box length y (m)")
    var("Lz", box[2], "box length z (m)")
    var("Rmin", rmin, "smallest radius (m)")
    var("Rmax", rmax, "largest radius (m)")
    var("rho_p", s["rho_p"], "particle density (kg/m^3)")
    var("rho_f", s["rho_f"], "fluid density (kg/m^3): added mass" +
        (", buoyancy" if gravity else ""))
    var("mu", s["viscosity"], "fluid viscosity (Pa s)")
    var("epsr", s["permittivity"], "relative permittivity")
    var("zeta", s["zeta"], "zeta potential (V); its sign is the charge sign")
    var("Emag", s["efield"], "|E| (V/m)")
    if vdw:
        var("AH", s["hamaker"], "Hamaker constant (J)")
    if dl:
        var("debye", dlayer["where"]["debye_length"],
            "Debye length 1/kappa (m): double layer Eq 11-12, q_eff Eq 6")
    if gravity:
        var("g", s["gravity"], f"|g| (m/s^2), along {s['gravity_axis']}")
    if brown:
        var("temp", s["temperature"], "temperature of the Brownian motion (K)")
        var("bseed", "4711", "seed of the Brownian forces")
    var("hmin", s["hmin"], "gap floor of the singular forces = deposition gap (m)")
    if lub:
        var("lubcut", cut["pair_cutoff_factor"], "pair lubrication cut-off / max(Ri,Rj), Eq 20")
        var("wallcut", cut["wall_cutoff_factor"], "electrode lubrication cut-off / R, Eq 21")
    if vdw:
        var("vdwcut", cut["pair_cutoff_factor"], "van der Waals cut-off / max(Ri,Rj), Eq 20")
    if dl:
        var("dlcut", cut["pair_cutoff_factor"], "double-layer cut-off / max(Ri,Rj), Eq 20")
    w("# Contact (GRANULAR, a safeguard): Hertz with material parameters, softened Young modulus")
    var("Emod", 1e8, "Young modulus (Pa)")
    var("nu", 0.3, "Poisson ratio")
    var("e_rest", 0.5, "restitution coefficient (damping tsuji)")
    var("kt", 10.0, "tangential stiffness (N/m), linear_history")
    var("xgt", 1.0, "tangential/normal damping ratio")
    var("fric", 0.3, "sliding friction coefficient")
    w("# Integration (fix epd/integrate adapt xfrac dtmin dtmax), from `epd plan`:")
    w(f"#   dtmin = {ts['dtmin_reason']}; dtmax = {ts['dtmax_reason']}")
    var("xfrac", ts["xfrac"], "largest move per step / R or gap")
    var("dtmin", ts["dtmin"], "smallest step (s)")
    var("dtmax", ts["dtmax"], "largest step (s)")
    var("inertia", "yes" if inertia else "no",
        "particle + added mass (no: overdamped, see above)")
    var("skin", cut["neighbor_skin"], "neighbor skin (m); the SI default of 1 mm is huge")
    var("maxsteps", "50000000", "safety cap on the run length (fix halt ends it)")
    var("nthermo", "1000", "thermo output interval (steps)")
    var("ndump", "0", "dump interval (steps); 0: first and last frame only")
    var("deplog", "deposition.log", "deposition log of fix epd/integrate")
    var("dumpfile", "dump.epd", "per-atom dump")
    w("")
    w("# ---------------------------------------------------------------- derived scales")
    w("variable        eps0      equal 8.8541878128e-12")
    w("variable        vinf      equal v_eps0*v_epsr*abs(v_zeta)*v_Emag/v_mu     # Eq 3")
    w("variable        tau0min   equal 2.0*(v_rho_p+0.5*v_rho_f)*v_Rmin^2/(9.0*v_mu)  # Eq 25")
    if dl:
        w("variable        kappa     equal 1.0/v_debye                  # inverse Debye length")
    w(f"# field towards the electrode {face}: E_{ax} = "
      f"{'-' if d_towards < 0 else ''}sign(zeta)*|E| (see the sign note above)")
    comps = {}
    for k, name in enumerate("xyz"):
        comps[name] = (f"{d_towards}*v_Emag*v_zeta/abs(v_zeta)" if k == dim else "0.0")
        w(f"variable        E{name}        equal {comps[name]}")
    if gravity:
        for k, name in enumerate("xyz"):
            gk = {1.0: "v_g", -1.0: "-v_g"}.get(float(g_vec[k]), "0.0")
            w(f"variable        g{name}        equal {gk}")
    w('print           "epd plan deck: v_inf = ${vinf} m/s, tau0(Rmin) = ${tau0min} s"')
    w("")
    w("# ---------------------------------------------------------------- system")
    w("units           si")
    w("atom_style      sphere")
    w("dimension       3")
    normal = "fm" if lo_face else "mf"
    bnd = " ".join(normal if k == dim else "p" for k in range(3))
    w(f"# {ax}: the electrode face fixed (f), the opposite face shrink-wrapped with the box as "
      "minimum (m), so that a particle pushed away from the electrode (Brownian motion, "
      "gravity) is not lost; the other directions periodic.")
    w(f"boundary        {bnd}")
    w("newton          on")
    w("comm_modify     vel yes                     # required by epd/integrate (and "
      "epd/lubricate)")
    w("region          box block 0.0 ${Lx} 0.0 ${Ly} 0.0 ${Lz}")
    w("create_box      1 box")
    w("# Centres at least Rmax + 2 um from the electrode and Rmax from the opposite face, and")
    w("# 2 Rmax + 1 um apart: no overlaps whatever radii they get.  Deterministic for a seed.")
    L_dim = "${L" + ax + "}"
    if lo_face:
        w("variable        ins0      equal v_Rmax+2e-6")
        w(f"variable        ins1      equal v_L{ax}-v_Rmax")
    else:
        w("variable        ins0      equal v_Rmax")
        w(f"variable        ins1      equal v_L{ax}-v_Rmax-2e-6")
    w("variable        dover     equal 2.0*v_Rmax+1e-6")
    bounds = ["EDGE EDGE"] * 3
    bounds[dim] = "${ins0} ${ins1}"
    w(f"region          inside block {' '.join(bounds)}")
    w("create_atoms    1 random ${natoms} ${seed} inside overlap ${dover} maxtry 1000 units box")
    w("# Radii uniform in [Rmin, Rmax]: the fraction is a hash of the (random) position, which,")
    w("# unlike atom-style random(), does not depend on the number of MPI ranks.")
    w("variable        hpos      atom 1e6*(x+2.0*y+3.0*z)*0.6180339887498949")
    w("variable        diam      atom 2.0*(v_Rmin+(v_Rmax-v_Rmin)*(v_hpos-floor(v_hpos)))")
    w("set             group all diameter v_diam")
    w("set             group all density ${rho_p}")
    w("velocity        all set 0.0 0.0 0.0")
    w("")
    w("# ---------------------------------------------------------------- interactions")
    gran = ("hertz/material ${Emod} ${e_rest} ${nu} tangential linear_history ${kt} ${xgt} "
            "${fric} damping tsuji")
    if lub or vdw or dl:
        w("# Contact (granular) + " + " + ".join(
            n for n, on in (("lubrication (Eqs 17, 18)", lub), ("van der Waals (Eq 16)", vdw),
                            ("double layer (Eqs 11, 12)", dl))
            if on) + " within the cut-off gap of Eq 20")
        w("pair_style      hybrid/overlay granular &")
        parts = []
        if lub:
            parts.append("epd/lubricate ${mu} cutoff ${lubcut} hmin ${hmin}")
        if vdw:
            parts.append("epd/vdw cutoff ${vdwcut} hmin ${hmin}")
        if dl:
            parts.append("epd/yukawa cutoff ${dlcut} hmin ${hmin}")
        for n, part in enumerate(parts):
            w(f"                {part}{' &' if n < len(parts) - 1 else ''}")
        w(f"pair_coeff      * * granular {gran}")
        if lub:
            w("pair_coeff      * * epd/lubricate")
        if vdw:
            w("pair_coeff      * * epd/vdw ${AH}")
        if dl:
            w("pair_coeff      * * epd/yukawa")
    else:
        w("# Contact only (granular): no lubrication, van der Waals or double layer in this "
          "scene")
        w("pair_style      granular")
        w(f"pair_coeff      * * {gran}")
    w("neighbor        ${skin} bin")
    w("neigh_modify    every 1 delay 0 check yes")
    w("")
    w("# ---------------------------------------------------------------- fixes (order matters)")
    w("# Mechanical contact with the electrode plane (a backstop: deposit freeze stops particles "
      "at hmin),")
    w("# defined before epd/field as that fix requires.")
    planes = ["NULL", "NULL"]
    planes[0 if lo_face else 1] = "0.0" if lo_face else "${L" + ax + "}"
    w(f"fix             electrode all wall/gran granular {gran} {ax}plane {' '.join(planes)}")
    coord = "0.0" if lo_face else L_dim
    field = ["fix             epd all epd/field efield ${Ex} ${Ey} ${Ez} zeta ${zeta} "
             "viscosity ${mu} &",
             "                permittivity ${epsr} fluid_density ${rho_f} &"]
    if gravity:
        field.append("                gravity ${gx} ${gy} ${gz} &")
    if dl:
        field.append("                kappa ${kappa} &")
    if lub:
        field.append(f"                wall {face} {coord} wall_cutoff ${{wallcut}} "
                     "wall_hmin ${hmin}")
    else:
        field.append(f"                wall {face} {coord} wall_lubrication no")
    for line in field:
        w(line)
    integ = "fix             integ all epd/integrate adapt ${xfrac} ${dtmin} ${dtmax} &"
    w(integ)
    tail = "                deposit freeze hmin ${hmin} log ${deplog} inertia ${inertia}"
    if brown:
        w(tail + " &")
        w("                temperature ${temp} seed ${bseed}")
    else:
        w(tail)
    w("variable        ndep      equal f_integ")
    w("fix             done all halt 1 v_ndep >= $(count(all)) error continue")
    w("")
    w("# ---------------------------------------------------------------- output")
    w("# f_integ = number deposited, f_integ[1] = next dt, [2] MINRES iterations, [4] lubricated "
      "free pairs;")
    w(f"# f_epd[13] = particles within the electrode cut-off.  Deposition log: one line per "
      f"event, touched = atom id or -{face_code} ({face}).")
    w("thermo_style    custom step time dt f_integ f_integ[1] f_integ[2] f_integ[4] f_epd[13] cpu")
    w("thermo_modify   format float %.17g")
    w("thermo          ${nthermo}")
    w('if "${ndump} > 0" then &')
    w('   "dump d all custom ${ndump} ${dumpfile} id type radius x y z vx vy vz f_integ" &')
    w("   else &")
    w('   "dump d all custom ${maxsteps} ${dumpfile} id type radius x y z vx vy vz f_integ"')
    w("dump_modify     d format float %.17g sort id")
    w("")
    w("run             ${maxsteps}")
    w("write_dump      all custom ${dumpfile}.final id type radius x y z vx vy vz f_integ &")
    w("                modify format float %.17g sort id")
    return "\n".join(L) + "\n"


# ------------------------------------------------------------------------------------------
# Command
# ------------------------------------------------------------------------------------------

def _option_line(opts: dict) -> str:
    """The options that differ from the paper's defaults, as command-line flags."""
    parts = []
    for s in SPECS:
        if s.name in ("deck", "json"):
            continue
        value, default = opts[s.name], s.default
        if s.name == "hmin":
            from . import core
            default = core.default_gap_floor()
        if s.name == "zeta" and opts["zeta10"]:
            continue
        if isinstance(default, tuple):
            default = list(default)
        if value == default:
            continue
        flag = "--" + s.name.replace("_", "-")
        if s.kind == "flag":
            parts.append(flag)
        elif isinstance(value, list):
            parts.append(flag + " " + " ".join(shlex.quote(f"{v:g}" if isinstance(v, float)
                                                           else str(v)) for v in value))
        else:
            parts.append(f"{flag} {value:g}" if isinstance(value, float) else f"{flag} {value}")
    return "epd plan " + " ".join(parts) if parts else "epd plan (the paper's defaults)"


def cmd_plan(args: argparse.Namespace) -> int:
    try:
        opts = settings_from(args)
        plan = make_plan(opts)
        deck_text = None
        if opts["deck"]:
            deck_text = make_deck(plan, _option_line(opts))
            try:
                Path(opts["deck"]).write_text(deck_text)
            except OSError as err:
                raise PlanError(f"cannot write the deck {opts['deck']}: {err}") from None
    except PlanError as err:
        print(f"epd plan: error: {err}", file=sys.stderr)
        return 2
    except RuntimeError as err:              # the core library is missing
        print(f"epd plan: error: {err}", file=sys.stderr)
        return 2
    try:
        if opts["json"]:
            if deck_text is not None:
                plan["deck"] = str(Path(opts["deck"]).resolve())
            print(json.dumps(_json_safe(plan), indent=2, allow_nan=False))
            if deck_text is not None:
                print(f"epd plan: wrote {opts['deck']}", file=sys.stderr)
        else:
            print(format_plan(plan))
            if deck_text is not None:
                print(f"\nDeck written to {opts['deck']} (run: lmp -in {opts['deck']})")
        sys.stdout.flush()
    except BrokenPipeError:                  # e.g. `epd plan | head`
        sys.stdout = None
    return 0
