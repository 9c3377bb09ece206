"""Hypothesis strategies that draw LAMMPS decks of the EPD styles from their documented grammar
(docs/*.rst), with values across and beyond their valid ranges, for tests/test_fuzz.py.

A drawn deck is a `DeckSpec`: the atoms (radii 1e-9 to 1e-2 m; overlapping, touching and
coincident pairs, atoms on or behind an electrode), the box, one line per style and the run.
`DeckSpec.must_fail` names a value outside a documented range (the deck must then stop with a
LAMMPS error); values inside the ranges, however extreme, may run or be refused. Specs are plain
data, so a failure found by the fuzzer is kept as an explicit spec in the regression tests.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

from hypothesis import strategies as st

from lammps_runner import write_sphere_data

FACES = ("xlo", "xhi", "ylo", "yhi", "zlo", "zhi")
R_MIN, R_MAX = 1e-9, 1e-2


@dataclasses.dataclass
class Wall:
    dim: int
    side: int       # +1 lo face, -1 hi face
    coord: float

    @property
    def face(self) -> str:
        return FACES[2 * self.dim + (0 if self.side > 0 else 1)]

    def gap(self, x, r) -> float:
        return self.side * (x[self.dim] - self.coord) - r


@dataclasses.dataclass
class DeckSpec:
    boundary: tuple[str, str, str]
    box: tuple[tuple[float, float], ...]
    radius: list[float]
    x: list[tuple[float, float, float]]
    v: list[tuple[float, float, float]]
    pair: str = ""                      # pair_style + pair_coeff lines ("" none)
    field: str = ""                     # the fix epd/field line ("" none)
    integrator: str = ""                # fix epd/integrate or fix nve/sphere line
    walls: list[Wall] = dataclasses.field(default_factory=list)
    timestep: float = 1e-6
    nsteps: int = 10
    nprocs: int = 1
    skin: float = 1e-6
    newton: str = "on"
    density: float = 2500.0
    must_fail: str = ""                 # why the deck must be refused ("" if it may run)

    @property
    def integrates(self) -> bool:
        return "epd/integrate" in self.integrator

    @property
    def hmin(self) -> float:
        """The deposition gap hmin of fix epd/integrate (default 4e-10 m)."""
        words = self.integrator.split()
        if "hmin" in words:
            try:
                return float(words[words.index("hmin") + 1])
            except (ValueError, IndexError):
                pass
        return 4e-10

    def render(self, workdir: Path) -> str:
        """Writes the data file into workdir and returns the deck. The last `run 0` re-builds
        the neighbor lists, so that LAMMPS loses (an error) atoms that left a fixed box."""
        write_sphere_data(workdir / "data.txt", self.box, self.radius, self.density, self.x,
                          v=self.v)
        thermo = "step time dt pe"
        if self.field:
            thermo += " " + " ".join(f"f_field[{k}]" for k in range(1, 14))
        if self.integrates:
            thermo += " f_int " + " ".join(f"f_int[{k}]" for k in range(1, 12))
        dep = " f_int" if self.integrates else ""
        return f"""units si
atom_style sphere
atom_modify map array
boundary {' '.join(self.boundary)}
newton {self.newton}
read_data data.txt
neighbor {self.skin:.17g} bin
neigh_modify every 1 delay 0 check yes
comm_modify vel yes
timestep {self.timestep:.17g}
{self.pair}
{self.field}
{self.integrator}
thermo_style custom {thermo}
thermo_modify format float %.17g
thermo 1
run {self.nsteps}
run 0 post no
write_dump all custom final.txt id radius x y z vx vy vz fx fy fz{dep} modify format float %.17g sort id
"""


# --------------------------------------------------------------------------------------------
# numbers: a valid range of the grammar, its edges, and what lies beyond
# --------------------------------------------------------------------------------------------
def fmt(x) -> str:
    return x if isinstance(x, str) else f"{x:.17g}"


def log_uniform(lo, hi):
    return st.floats(math.log10(lo), math.log10(hi)).map(lambda e: 10.0 ** e)


def signed(values):
    return st.tuples(values, st.sampled_from([1.0, -1.0])).map(lambda t: t[0] * t[1])


BEYOND = ["0", "-1", "1e300", "-1e300", "1e-300", "nan", "inf", "abc"]


@st.composite
def number(draw, lo, hi, kind="positive", wild=False):
    """(text, valid) for a keyword value: kind positive (> 0), nonneg (>= 0) or any, usually in
    [lo, hi]; a wild value is one of BEYOND one time in five, in [lo, hi] * 1e-12..1e12 two in
    five."""
    # (hypothesis draws small integers most often: 0 is the usual value)
    pick = draw(st.integers(0, 4)) if wild else 0
    if pick == 4:
        text = draw(st.sampled_from(BEYOND))
    else:
        if pick >= 2:    # far beyond the usual, inside the documented range
            lo, hi = lo * 1e-12, hi * 1e12
        mag = draw(st.one_of(log_uniform(lo, hi), st.sampled_from([lo, hi])))
        text = fmt(draw(signed(st.just(mag))) if kind == "any" else mag)
    try:
        value = float(text)
    except ValueError:
        return text, False
    if not math.isfinite(value) or text in ("nan", "inf"):
        return text, False
    ok = {"positive": value > 0, "nonneg": value >= 0, "any": True}[kind]
    return text, ok


class Grammar:
    """Collects keyword/value words and the first documented range they violate."""

    def __init__(self, draw, wild=False):
        self.draw = draw
        self.wild = wild
        self.words: list[str] = []
        self.invalid = ""
        self.bad: list[tuple[str, str]] = []    # (keyword, why) of every invalid value

    def value(self, key, lo, hi, kind="positive"):
        text, ok = self.draw(number(lo, hi, kind, self.wild))
        if not ok:
            self.bad.append((key.split()[0], f"{key} {text}"))
            self.invalid = self.invalid or f"{key} {text}"
        return text

    def keyword(self, key, *values):
        self.words += [key, *values]

    def maybe(self) -> bool:
        return self.draw(st.booleans())


# --------------------------------------------------------------------------------------------
# the styles
# --------------------------------------------------------------------------------------------
@st.composite
def gap_keywords(draw, g: Grammar):
    for key, lo, hi in (("cutoff", 0.1, 3.0), ("hmin", 1e-10, 1e-8)):
        if draw(st.integers(0, 2)) == 0:
            g.keyword(key, g.value(key, lo, hi))
    return g


@st.composite
def pair_lines(draw, wild=False):
    """(lines, invalid): none, epd/lubricate, epd/vdw or both under hybrid/overlay."""
    which = draw(st.sampled_from(["none", "lubricate", "vdw", "both", "both"]))
    if which == "none":
        return "", ""
    lub = Grammar(draw, wild)
    lub.keyword("epd/lubricate", lub.value("mu", 1e-4, 1.0))
    draw(gap_keywords(lub))
    if draw(st.integers(0, 2)) == 0:
        lub.keyword("resistance", draw(st.sampled_from(["paper", "accurate"])))
    vdw = Grammar(draw, wild)
    vdw.keyword("epd/vdw")
    draw(gap_keywords(vdw))
    a_h = vdw.value("A_H", 1e-21, 1e-18, kind="any")
    if which == "lubricate":
        return f"pair_style {' '.join(lub.words)}\npair_coeff * *", lub.invalid
    if which == "vdw":
        return f"pair_style {' '.join(vdw.words)}\npair_coeff * * {a_h}", vdw.invalid
    return (f"pair_style hybrid/overlay {' '.join(lub.words)} {' '.join(vdw.words)}\n"
            f"pair_coeff * * epd/lubricate\npair_coeff * * epd/vdw {a_h}",
            lub.invalid or vdw.invalid)


@st.composite
def field_line(draw, walls: list[Wall], periodic: tuple[bool, bool, bool], wild=False):
    """(line, invalid) of fix epd/field with the electrode planes `walls`."""
    g = Grammar(draw, wild)
    g.keyword("efield", *[g.value("efield", 1.0, 1e5, "any") if draw(st.booleans()) else "0"
                          for _ in range(3)])
    g.keyword("zeta", g.value("zeta", 1e-4, 0.1, "any"))
    g.keyword("viscosity", g.value("viscosity", 1e-4, 1.0))
    g.keyword("permittivity", g.value("permittivity", 1.0, 100.0))
    if g.maybe():
        g.keyword("kappa", g.value("kappa", 1e5, 1e10))
    if g.maybe():
        g.keyword("gravity", *[g.value("gravity", 0.1, 10.0, "any") for _ in range(3)])
    if g.maybe():
        g.keyword("fluid_density", g.value("fluid_density", 100.0, 3000.0, "nonneg"))
    periodic_wall = ""
    for w in walls:
        g.keyword("wall", w.face, fmt(w.coord))
        if periodic[w.dim] and not periodic_wall:
            periodic_wall = f"wall {w.face} on a periodic dimension"
    g.invalid = g.invalid or periodic_wall
    if walls and draw(st.integers(0, 2)) == 0:
        g.keyword("wall_cutoff", g.value("wall_cutoff", 0.1, 3.0))
    if walls and draw(st.integers(0, 2)) == 0:
        g.keyword("wall_hmin", g.value("wall_hmin", 1e-10, 1e-8))
    if walls and draw(st.integers(0, 3)) == 0:
        g.keyword("wall_lubrication", draw(st.sampled_from(["yes", "no"])))
    if walls and draw(st.integers(0, 2)) == 0:
        g.keyword("wall_resistance", draw(st.sampled_from(["paper", "accurate"])))
    words = g.words
    # keywords in any order: the grammar does not fix it
    pairs, k = [], 0
    while k < len(words):
        n = {"efield": 4, "gravity": 4, "wall": 3}.get(words[k], 2)
        pairs.append(words[k:k + n])
        k += n
    pairs = draw(st.permutations(pairs))
    if wild and draw(st.integers(0, 9)) == 9:    # a keyword missing
        dropped = pairs.pop(draw(st.integers(0, len(pairs) - 1)))
        left = {p[0] for p in pairs}
        reasons = [why for key, why in g.bad if key in left]
        reasons += [f"wall {p[1]} on a periodic dimension" for p in pairs
                    if p[0] == "wall" and periodic[FACES.index(p[1]) // 2]]
        if dropped[0] in ("efield", "zeta", "viscosity", "permittivity"):
            reasons.append(f"missing {dropped[0]}")
        g.invalid = reasons[0] if reasons else ""
    return "fix field all epd/field " + " ".join(w for p in pairs for w in p), g.invalid


@st.composite
def integrate_line(draw, tau: float, wild=False):
    """(line, invalid, adaptive) of fix epd/integrate; tau is a time scale of the scene."""
    g = Grammar(draw, wild)
    adaptive = draw(st.booleans())
    if adaptive:
        bad_xfrac = st.sampled_from([0.0, 1.0, 1.5, -0.1])
        xfrac = draw(st.one_of(st.floats(0.01, 0.5), bad_xfrac) if wild else st.floats(0.01, 0.5))
        dtmin = g.value("adapt dtmin", tau * 1e-6, tau * 1e-2)
        dtmax = g.value("adapt dtmax", tau * 1e-2, tau * 1e4)
        g.keyword("adapt", fmt(xfrac), dtmin, dtmax)
        if not (0.0 < xfrac < 1.0) and not g.invalid:
            g.invalid = f"adapt xfrac {xfrac}"
        try:
            if float(dtmax) < float(dtmin) and not g.invalid:
                g.invalid = "adapt dtmax < dtmin"
        except ValueError:
            pass
    if g.maybe():
        g.keyword("deposit", draw(st.sampled_from(["freeze", "contact"] + ["stick"] * wild)))
        if g.words[-1] == "stick" and not g.invalid:
            g.invalid = "deposit stick"
    if draw(st.integers(0, 2)) == 0:
        g.keyword("hmin", g.value("hmin", 1e-10, 1e-8))
    if draw(st.integers(0, 3)) == 0:
        g.keyword("range", g.value("range", 0.1, 3.0))
    if draw(st.integers(0, 3)) == 0:
        t = g.value("temperature", 1.0, 1000.0, "nonneg")
        g.keyword("temperature", t)
        if not wild or draw(st.integers(0, 3)) > 0:
            g.keyword("seed", str(draw(st.integers(1, 2**31 - 1))))
        else:
            try:
                if float(t) > 0 and not g.invalid:
                    g.invalid = "temperature without seed"
            except ValueError:
                pass
    for key in ("inertia", "substep"):
        if draw(st.integers(0, 3)) == 0:
            g.keyword(key, draw(st.sampled_from(["yes", "no"])))
    if draw(st.integers(0, 3)) == 0:
        g.keyword("capture", draw(st.sampled_from(["catch", "resolve"])))
    if draw(st.integers(0, 4)) == 0:
        g.keyword("max_move", g.value("max_move", 1e-9, 1e-3))
    if draw(st.integers(0, 4)) == 0:
        g.keyword("cg_tol", g.value("cg_tol", 1e-14, 1e-6))
    g.keyword("log", "deposits.log")
    return "fix int all epd/integrate " + " ".join(g.words), g.invalid, adaptive


# --------------------------------------------------------------------------------------------
# the atoms
# --------------------------------------------------------------------------------------------
def unit_vector(draw):
    v = draw(st.tuples(*[st.floats(-1.0, 1.0)] * 3))
    n = math.sqrt(sum(c * c for c in v))
    return (1.0, 0.0, 0.0) if n < 1e-3 else tuple(c / n for c in v)


@st.composite
def scene(draw, natoms_max=200):
    """Radii, box, walls and positions: uniform, and touching, overlapping, coincident pairs,
    atoms on (or behind) an electrode."""
    natoms = draw(st.one_of(st.integers(1, 6), st.integers(1, 6), st.integers(7, natoms_max)))
    r_lo = draw(st.one_of(log_uniform(R_MIN, R_MAX), st.sampled_from([R_MIN, R_MAX])))
    r_hi = min(R_MAX, r_lo * draw(st.sampled_from([1.0, 2.0, 10.0, 1e3, 1e7])))
    radius = [draw(log_uniform(r_lo, r_hi)) if r_hi > r_lo else r_lo for _ in range(natoms)]
    rmax = max(radius)
    side = rmax * draw(st.floats(3.0, 12.0)) * max(1.0, natoms ** (1.0 / 3.0))
    boundary = tuple(draw(st.sampled_from(["f", "p", "f"])) for _ in range(3))
    box = tuple((0.0, side) for _ in range(3))
    walls = []
    for dim in range(3):
        for s in (1, -1):
            if draw(st.integers(0, 1 if dim == 0 else 3)) == 0:
                if boundary[dim] == "p" and draw(st.integers(0, 9)) > 0:
                    continue
                inset = draw(st.sampled_from([0.0, 0.0, 0.1]))
                walls.append(Wall(dim, s, side * (inset if s > 0 else 1.0 - inset)))
    x, v = [], []
    eps = 1e-9 * side
    # uniform positions in front of the electrodes (or anywhere in the box, one deck in five)
    front = [[0.0, side] for _ in range(3)]
    if draw(st.integers(0, 4)) < 4:
        for w in walls:
            front[w.dim][0 if w.side > 0 else 1] = w.coord
    for i, r in enumerate(radius):
        how = draw(st.sampled_from(["uniform"] * 5 + ["touch", "overlap", "coincident",
                                                      "electrode"]))
        p = [draw(st.floats(lo + r, hi - r)) if hi - lo > 2 * r else 0.5 * (lo + hi)
             for lo, hi in front]
        if how in ("touch", "overlap", "coincident") and i > 0:
            j = draw(st.integers(0, i - 1))
            gap = {"touch": draw(st.sampled_from([0.0, 4e-10, 1e-12])),
                   "overlap": -draw(st.floats(0.0, 1.0)) * min(r, radius[j]),
                   "coincident": -(r + radius[j])}[how]
            n = unit_vector(draw)
            p = [x[j][d] + (r + radius[j] + gap) * n[d] for d in range(3)]
        elif how == "electrode" and walls:
            w = draw(st.sampled_from(walls))
            gap = draw(st.sampled_from([0.0, 4e-10, 1e-9, -0.5 * r, -r, -1.5 * r]))
            p[w.dim] = w.coord + w.side * (r + gap)
        x.append(tuple(min(max(c, lo + eps), hi - eps) for c, (lo, hi) in zip(p, box)))
        if draw(st.integers(0, 3)) == 0:
            speed = draw(log_uniform(1e-9, 1e-3))
            n = unit_vector(draw)
            v.append(tuple(speed * c for c in n))
        else:
            v.append((0.0, 0.0, 0.0))
    return boundary, box, radius, x, v, walls


@st.composite
def decks(draw, natoms_max=200, nprocs=(1, 2)):
    boundary, box, radius, x, v, walls = draw(scene(natoms_max))
    periodic = tuple(b == "p" for b in boundary)
    rmin, rmax = min(radius), max(radius)
    # one deck in four may hold values beyond the documented ranges
    wild = draw(st.integers(0, 3)) == 3
    pair, invalid_pair = draw(pair_lines(wild))
    field, invalid_field = draw(field_line(walls, periodic, wild))
    # time scale: the speed-up time of the smallest particle in water
    tau = 2.0 * 2500.0 * rmin * rmin / (9.0 * 1e-3)
    if draw(st.integers(0, 4)) == 4:
        integrator, invalid_int, adaptive = "fix nve all nve/sphere", "", False
    else:
        integrator, invalid_int, adaptive = draw(integrate_line(tau, wild))
    spec = DeckSpec(boundary=boundary, box=box, radius=radius, x=x, v=v, pair=pair, field=field,
                    integrator=integrator, walls=walls,
                    timestep=tau * draw(log_uniform(1e-3, 1e3)),
                    nsteps=draw(st.integers(1, 30)), nprocs=draw(st.sampled_from(nprocs)),
                    skin=rmax * draw(st.floats(0.1, 2.0)),
                    newton=draw(st.sampled_from(["on", "off"])))
    spec.must_fail = invalid_pair or invalid_field or invalid_int
    if not spec.must_fail and spec.integrates:
        for i, xi in enumerate(x):
            for w in walls:
                if w.side * (xi[w.dim] - w.coord) < 0.0:
                    spec.must_fail = f"atom {i + 1} behind the electrode {w.face}"
    return spec


def spec_from_json(path: Path) -> DeckSpec:
    """A deck kept as a regression: {"why": ..., "spec": the fields of DeckSpec}."""
    fields = dict(json.loads(Path(path).read_text())["spec"])
    fields["walls"] = [Wall(**w) for w in fields.get("walls", [])]
    fields["boundary"] = tuple(fields["boundary"])
    fields["box"] = tuple(tuple(b) for b in fields["box"])
    fields["x"] = [tuple(p) for p in fields["x"]]
    fields["v"] = [tuple(p) for p in fields["v"]]
    return DeckSpec(**fields)
