"""The LAMMPS deck of `epd plan --deck`: a scene with only the forces it needs."""

from __future__ import annotations

import math
import textwrap

from .plan_model import _axis_vector, _force
from .plan_options import FACES, PlanError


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
