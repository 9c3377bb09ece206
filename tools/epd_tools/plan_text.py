"""Text output of `epd plan`: tables and JSON."""

from __future__ import annotations

import math

import numpy as np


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
