"""Structure of the deposit with freud (freud-analysis): contacts and coordination numbers of
the deposited spheres, and the radial distribution function g(r) of their centres.

The box is periodic in y and z and not in x (the electrode at xlo).  Two deposited spheres are
in contact when their surface gap is at most `contact_gap` (the deposit holds them at hmin);
a sphere touches the electrode when x - R - xe <= contact_gap.  (The packing-fraction profile
is deposition.packing_profile: exact sphere-slab volumes.)
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass
class Structure:
    coordination: np.ndarray      # (n,) contacts with other deposited spheres
    electrode: np.ndarray         # (n,) bool: touches the electrode
    pairs: np.ndarray             # (m, 2) indices of the contacts, i < j
    gaps: np.ndarray              # (m,) their surface gaps
    r: np.ndarray                 # bin centres of g(r)
    rdf: np.ndarray               # g(r)
    n_r: np.ndarray               # cumulative number of neighbours within r
    thickness: float              # of the deposit's slab (electrode to the highest top)

    def slab_rdf(self) -> np.ndarray:
        """g(r) of uncorrelated points in the slab: the part of a shell of radius r about a
        point of the slab that lies in the slab, averaged over the slab."""
        t = self.thickness
        return np.where(self.r < t, 1.0 - self.r / (2.0 * t), t / (2.0 * np.maximum(self.r, t)))


def _freud_system(xyz, box, reach: float):
    """A freud box and the points in it: periodic in y and z as the run; along x (not periodic
    in the run, and freud's pair queries need periodic boxes) the deposit's extent plus twice
    `reach`, so that no pair within reach is formed through the x boundary."""
    import freud

    lengths = box[:, 1] - box[:, 0]
    lengths[0] += 2.0 * reach
    fbox = freud.box.Box(*lengths)
    centred = np.asarray(xyz, float) - box[:, 0] - 0.5 * lengths
    centred[:, 0] += reach
    return fbox, centred


def analyse(xyz, radius, box, electrode: float, contact_gap: float,
            bins: int = 100) -> Structure:
    """Contacts, coordination and g(r) of the deposited spheres at xyz (n, 3) with radii (n,).
    g(r) is normalised by the density of the deposit (its slab from the electrode to the top
    of the highest sphere, thickness T), so that uncorrelated centres would give
    Structure.slab_rdf(): 1 - r/(2T) for r < T, T/(2r) beyond."""
    import freud

    xyz, radius, box = np.asarray(xyz, float), np.asarray(radius, float), np.asarray(box, float)
    n = radius.size
    lengths = box[:, 1] - box[:, 0]
    r_max = 0.49 * float(min(lengths[1], lengths[2]))
    dbox = box.copy()                            # the deposit's slab along x
    dbox[0] = [min(electrode, float(np.min(xyz[:, 0] - radius))) if n else electrode,
               float(np.max(xyz[:, 0] + radius)) if n else electrode + 1.0]
    reach = 2.0 * float(radius.max()) + contact_gap if n else 0.0
    fbox, pts = _freud_system(xyz, dbox, max(reach, r_max))
    if n > 1:
        nlist = freud.locality.AABBQuery(fbox, pts).query(
            pts, dict(r_max=reach, exclude_ii=True)).toNeighborList()
        i, j = nlist.query_point_indices, nlist.point_indices
        # freud finds the pairs (in single precision); their gaps in double precision
        d = xyz[j] - xyz[i]
        d[:, 1:] -= lengths[1:] * np.round(d[:, 1:] / lengths[1:])     # periodic y, z
        gap = np.linalg.norm(d, axis=1) - radius[i] - radius[j]
        keep = (gap <= contact_gap) & (i < j)
        pairs, gaps = np.column_stack([i[keep], j[keep]]), gap[keep]
    else:
        pairs, gaps = np.empty((0, 2), int), np.empty(0)
    coordination = np.bincount(pairs.ravel(), minlength=n)
    touches = xyz[:, 0] - radius - electrode <= contact_gap
    if n > 1:
        rdf = freud.density.RDF(bins=bins, r_max=r_max)
        rdf.compute(system=(fbox, pts), reset=True)
        slab = float(dbox[0, 1] - dbox[0, 0])
        r, g, nr = rdf.bin_centers, rdf.rdf * slab / fbox.Lx, rdf.n_r
    else:
        r = np.linspace(0.5, bins - 0.5, bins) * r_max / bins
        g, nr = np.zeros(bins), np.zeros(bins)
    return Structure(coordination, touches, pairs, gaps, np.asarray(r), np.asarray(g),
                     np.asarray(nr), float(dbox[0, 1] - dbox[0, 0]))


def plot_coordination(path, st: Structure) -> None:
    from .plots import figure, save

    plt, fig = figure()
    ax = fig.add_subplot(111)
    z = st.coordination
    edges = np.arange(-0.5, (z.max() if z.size else 0) + 1.5)
    ax.hist([z[st.electrode], z[~st.electrode]], bins=edges, stacked=True,
            label=["touching the electrode", "on the deposit only"], color=["C0", "C1"])
    ax.set_xlabel("contacts with other deposited spheres")
    ax.set_ylabel("number of spheres")
    ax.set_title(f"Coordination of the deposit: mean {z.mean() if z.size else 0:.3g}")
    ax.legend()
    fig.tight_layout()
    save(plt, fig, path)


def plot_rdf(path, st: Structure) -> None:
    from .plots import figure, save

    plt, fig = figure()
    ax = fig.add_subplot(111)
    ax.plot(st.r * 1e6, st.rdf, color="C0")
    ax.plot(st.r * 1e6, st.slab_rdf(), "--", color="0.5",
            label=f"uncorrelated centres in the deposit's slab (T = {st.thickness * 1e6:.3g} um)")
    ax.legend(fontsize=8)
    ax.set_xlabel("centre distance r (um)")
    ax.set_ylabel("g(r)")
    ax.set_title("Radial distribution of the deposited centres (freud)")
    fig.tight_layout()
    save(plt, fig, path)


def write(out, ids, xyz, radius, box, electrode: float, contact_gap: float) -> tuple[list, str]:
    """coordination.csv/.png and rdf.csv/.png of the deposited spheres; (files, summary line)."""
    from .analyze_io import write_csv

    try:
        st = analyse(xyz, radius, box, electrode, contact_gap)
    except ImportError as err:
        return [], f"not analysed: freud is not installed ({err}): pip install freud-analysis"
    write_csv(out / "coordination.csv", ["id", "radius_m", "x_m", "contacts",
                                         "touches_electrode"],
              zip(ids, radius, xyz[:, 0], st.coordination, st.electrode.astype(int)),
              ["%d", "%.10g", "%.10g", "%d", "%d"])
    write_csv(out / "rdf.csv", ["r_m", "g_r", "n_r"], zip(st.r, st.rdf, st.n_r),
              ["%.8g", "%.8g", "%.8g"])
    plot_coordination(out / "coordination.png", st)
    plot_rdf(out / "rdf.png", st)
    z = st.coordination
    line = (f"{len(st.pairs)} contacts (surface gap <= {contact_gap:g} m) among {z.size} "
            f"deposited spheres, mean coordination {z.mean() if z.size else 0:.3g}, "
            f"{int(st.electrode.sum())} on the electrode")
    return ["coordination.csv", "coordination.png", "rdf.csv", "rdf.png"], line
