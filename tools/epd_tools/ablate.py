"""`epd ablate`: which force makes fine particles deposit first?

Reruns the paper's EPD scene (inputs/in.paper_epd) with each of inertia, lubrication (pair and
electrode) and van der Waals switched off alone, and with the accurate lubrication resistances
(Jeffrey & Onishi pair, Brenner electrode: `resistance accurate`) instead of the paper's
leading-order Eqs 17 and 19, and compares with the full model: the rank correlation of
deposition time with radius, and the mean delay per size class, where the delay of a particle is
its deposition time minus its straight-line travel time (x0 - R)/v_inf; for the accurate
resistances also the change of each particle's deposition time.
Writes ablation.csv, ablation.md and ablation.png, and prints the table.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from . import core, deposition
from .deplog import read_deposition_log
from .report_common import describe_change, time_change
from .dump import read_dump
from .paper import add_progress_options, add_var_option, run_paper_scene, var_arguments

VARIANTS = {
    "full model": [],
    "no inertia": ["-var", "inertia", "no"],
    "no lubrication": ["-var", "lubrication", "no"],
    "no vdW": ["-var", "vdw", "no"],
    "accurate resistances": ["-var", "resistance", "accurate"],
}


def summarize(cost: dict, nclasses: int, vinf: float) -> dict:
    traj = read_dump(cost["dump"])
    log = read_deposition_log(cost["deplog"])
    dep = deposition.deposition_table(traj, log, float(traj.box[0, 0]), nclasses, vinf)
    isdep = np.isfinite(dep.time)
    classes = deposition.class_table(dep, nclasses)
    return dict(n=int(dep.ids.size), deposited=int(isdep.sum()),
                rho_time_radius=deposition.spearman(dep.radius[isdep], dep.time[isdep]),
                rho_delay_radius=deposition.spearman(dep.radius[isdep], dep.delay[isdep]),
                last=float(np.nanmax(dep.time)), classes=classes, steps=cost["steps"],
                loop_time=cost["loop_time"], times=log.by_id("time"))


def cmd_ablate(args: argparse.Namespace) -> int:
    out = Path(args.out)
    vinf = core.smoluchowski_speed(core.Scene())
    overrides = var_arguments(args)
    results = {}
    for name, extra in VARIANTS.items():
        workdir = out / name.replace(" ", "_")
        print(f"epd ablate: {name} ...", flush=True)
        cost = run_paper_scene(workdir, args.xfrac, 0, overrides + extra, args.quiet,
                               label=f"ablate: {name}")
        results[name] = summarize(cost, args.classes, vinf)

    edges = results["full model"]["classes"]
    header = ["variant", "deposited", "steps", "loop time (s)", "last deposition (s)",
              "rho(t, R)", "rho(delay, R)"] + [
        f"delay R {c['r_lo'] * 1e6:.0f}-{c['r_hi'] * 1e6:.0f} um (s)" for c in edges]
    rows = []
    for name, r in results.items():
        rows.append([name, f"{r['deposited']}/{r['n']}", str(r["steps"]), f"{r['loop_time']:.3g}",
                     f"{r['last']:.4g}", f"{r['rho_time_radius']:+.3f}",
                     f"{r['rho_delay_radius']:+.3f}"] +
                    [f"{c['mean_delay']:.4g}" for c in r["classes"]])
    with open(out / "ablation.csv", "w") as fh:
        fh.write(",".join(h.replace(",", ";") for h in header) + "\n")
        for row in rows:
            fh.write(",".join(row) + "\n")
    md = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    md += ["| " + " | ".join(row) + " |" for row in rows]
    change = time_change(results["full model"]["times"], results["accurate resistances"]["times"])
    md += ["", describe_change(change, "Accurate resistances against the full model (paper's "
                                       "Eqs 17, 19)") + "."]
    (out / "ablation.md").write_text("\n".join(md) + "\n")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    centres = np.array([0.5 * (c["r_lo"] + c["r_hi"]) for c in edges]) * 1e6
    for name, r in results.items():
        ax.plot(centres, [max(c["mean_delay"], 1e-3) for c in r["classes"]], "o-",
                label=f"{name} (rho = {r['rho_time_radius']:+.2f})")
    ax.set_xlabel("radius class centre (um)")
    ax.set_ylabel("mean delay after straight-line travel (s)")
    ax.set_yscale("log")
    ax.set_title("Paper EPD scene: what delays large particles")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "ablation.png", dpi=100)
    plt.close(fig)

    print("\n".join(md))
    print(f"epd ablate: wrote {out / 'ablation.csv'}, {out / 'ablation.md'}, {out / 'ablation.png'}")
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("ablate", help="rerun the paper scene without inertia, lubrication "
                              "or vdW and compare deposition order and delays",
                              description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="runs/ablate", help="output folder (default %(default)s)")
    p.add_argument("--xfrac", type=float, default=0.05, help="adaptive step accuracy")
    p.add_argument("--classes", type=int, default=5, help="number of radius classes")
    add_var_option(p)
    add_progress_options(p)
    p.set_defaults(func=cmd_ablate)


if __name__ == "__main__":
    from .cli import main

    sys.exit(main(["ablate", *sys.argv[1:]]))
