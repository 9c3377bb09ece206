"""`epd plan`: the scene planner (section 2.3 of Lavrov's EPD-DEM paper, Tables 1 and 2).

From a scene's parameters (command-line flags and/or a TOML file; with no arguments: the
paper's parameters of inputs/paper_scene.toml) it prints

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

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

from .plan_deck import make_deck
from .plan_model import make_plan
from .plan_options import SPECS, PlanError, add_arguments, settings_from
from .plan_text import _json_safe, format_plan


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "plan", help="plan a scene: scales, force ratios, needed forces, time steps, deck",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(p)
    p.set_defaults(func=cmd_plan)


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
