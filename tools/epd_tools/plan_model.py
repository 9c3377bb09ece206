"""The plan of `epd plan`: the numbers come from the C++ core (epd_tools.core); this module only
combines them (minima, maxima, ratios, step counts)."""

from __future__ import annotations

import math

import numpy as np

from .plan_options import CONFIG_KEYS

PAPER = ("A. Lavrov, Discrete-element model of electrophoretic deposition in systems with small "
         "Debye length (equation and table numbers)")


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
        # the electrode lubrication (Eq 19) adds the length of its resistance between h = R
        # and hmin to the travel (the core's R/h: R ln(R/hmin))
        lub = core.lubrication_length(lambda g: core.wall_lubrication_ratio(rs[:, None], g),
                                      np.maximum(rs, hmin), hmin)
        with np.errstate(divide="ignore", invalid="ignore"):
            t_dep = np.where(approach > 0, tau0 + (travel + lub) / approach, np.inf)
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


def _force(plan, prefix):
    return next(f for f in plan["forces"] if f["name"].startswith(prefix))
