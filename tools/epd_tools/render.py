"""3D pictures of the deposit like Fig 2 of the paper, and a short movie of the deposition,
rendered headless with OVITO's Python module (PyPI `ovito`, its Tachyon software renderer).

Spheres of the true radii, coloured by radius or by deposition time (not yet deposited: grey),
seen obliquely with the electrode (x = xlo) on the left; a colour bar is added with matplotlib.
Rendering needs a Vulkan loader even for Tachyon (Debian: libvulkan1 mesa-vulkan-drivers):
unavailable() says what is missing, and `epd analyze` then writes everything else.
"""

from __future__ import annotations

import ctypes.util
import importlib.util
import tempfile
from pathlib import Path

import numpy as np

from .plots import DPI, FIG_SIZE, figure, save

SIZE = (int(FIG_SIZE[0] * DPI), int(FIG_SIZE[1] * DPI))
MOVIE_SIZE = (480, 360)
MOVIE_FRAMES = 24
CAMERA = (-0.6, 1.0, -0.45)          # along +y and -x: x runs to the right, the electrode face (x = xlo) is seen from inside


def unavailable() -> str | None:
    """None when 3D pictures can be rendered, else why not (and what to install)."""
    try:
        found = importlib.util.find_spec("ovito.vis") is not None
    except ImportError:
        found = False
    if not found:
        return "OVITO's Python module is not installed: pip install ovito (tools/requirements.txt)"
    if ctypes.util.find_library("vulkan") is None:
        return ("no Vulkan loader for OVITO's renderer: apt-get install libvulkan1 "
                "mesa-vulkan-drivers")
    return None


def colours(values, lo: float, hi: float, cmap: str) -> np.ndarray:
    """RGB per value on a matplotlib colour map over [lo, hi]; nan -> light grey."""
    import matplotlib

    v = np.asarray(values, float)
    span = hi - lo if hi > lo else 1.0
    rgb = matplotlib.colormaps[cmap](np.clip((np.nan_to_num(v, nan=lo) - lo) / span, 0, 1))[:, :3]
    rgb[~np.isfinite(v)] = 0.8
    return rgb


class Scene3D:
    """One OVITO scene (the cell and the spheres of one frame) and its camera."""

    def __init__(self, box: np.ndarray):
        from ovito.pipeline import Pipeline, StaticSource
        from ovito.vis import Viewport

        self.box = np.asarray(box, float)
        self.source = StaticSource()
        self.pipeline = Pipeline(source=self.source)
        self.pipeline.add_to_scene()
        self.viewport = Viewport(type=Viewport.Type.Perspective, camera_dir=CAMERA)

    def _data(self, positions, radius, rgb):
        from ovito.data import DataCollection

        data = DataCollection()
        lengths = self.box[:, 1] - self.box[:, 0]
        cell = data.create_cell(np.column_stack([np.diag(lengths), self.box[:, 0]]),
                                pbc=(False, True, True))
        cell.vis.line_width = 2e-3 * float(lengths.max())
        cell.vis.rendering_color = (0.4, 0.4, 0.4)
        particles = data.create_particles(count=len(radius))
        particles.create_property("Position", data=np.asarray(positions, float))
        particles.create_property("Radius", data=np.asarray(radius, float))
        particles.create_property("Color", data=np.asarray(rgb, float))
        return data

    def render(self, path: Path, positions, radius, rgb, size=SIZE, quality: bool = True) -> None:
        from ovito.vis import TachyonRenderer

        self.source.data = self._data(positions, radius, rgb)
        self.viewport.zoom_all(size=size)
        renderer = TachyonRenderer(ambient_occlusion=quality, antialiasing=quality)
        self.viewport.render_image(size=size, filename=str(path), renderer=renderer,
                                   background=(1.0, 1.0, 1.0))


def with_colour_bar(picture: Path, out: Path, title: str, label: str, lo: float, hi: float,
                    cmap: str) -> None:
    """The rendered picture with a title and a matplotlib colour bar, FIG_SIZE * DPI pixels."""
    import matplotlib
    import matplotlib.image as mpimg

    plt, fig = figure()
    ax = fig.add_axes([0.0, 0.0, 0.80, 0.92])
    ax.imshow(mpimg.imread(picture))
    ax.set_axis_off()
    cax = fig.add_axes([0.80, 0.12, 0.03, 0.72])
    sm = matplotlib.cm.ScalarMappable(matplotlib.colors.Normalize(lo, hi), cmap)
    fig.colorbar(sm, cax=cax, label=label)
    fig.suptitle(title, fontsize=10)
    save(plt, fig, out)


def render_deposit(out: Path, times, positions, final, radius, deptime, box) -> list[str]:
    """deposit_3d_radius.png, deposit_3d_time.png (the final positions `final`: the last frame,
    or the deposition event of a particle deposited after it) and deposition_3d.gif (up to
    MOVIE_FRAMES frames of the dump, coloured by radius: deposited particles in full colour,
    the others paler).  positions (nf, n, 3); deptime (n,) nan = never deposited."""
    from PIL import Image

    out = Path(out)
    um = 1e6
    r_lo, r_hi = float(radius.min()), float(radius.max())
    done = np.isfinite(deptime)
    t_lo, t_hi = (float(deptime[done].min()), float(deptime[done].max())) if done.any() \
        else (0.0, 1.0)
    scene = Scene3D(box)
    written = []
    with tempfile.TemporaryDirectory(prefix="epd_render_") as tmp:
        raw = Path(tmp) / "raw.png"
        t_end = max(float(times[-1]), t_hi if done.any() else 0.0)
        scene.render(raw, final, radius, colours(radius, r_lo, r_hi, "viridis"))
        with_colour_bar(raw, out / "deposit_3d_radius.png", f"Deposit at t = {t_end:.4g} s "
                        f"({int(done.sum())}/{radius.size} deposited), coloured by radius",
                        "radius (um)", r_lo * um, r_hi * um, "viridis")
        scene.render(raw, final, radius, colours(deptime, t_lo, t_hi, "plasma"))
        with_colour_bar(raw, out / "deposit_3d_time.png", "Deposit coloured by deposition time "
                        "(grey: not deposited)", "deposition time (s)", t_lo, t_hi, "plasma")
        written += ["deposit_3d_radius.png", "deposit_3d_time.png"]
        frames = np.unique(np.linspace(0, len(times) - 1, MOVIE_FRAMES).round().astype(int))
        images = []
        base = colours(radius, r_lo, r_hi, "viridis")
        for k in frames:
            pending = ~(deptime <= times[k])
            rgb = np.where(pending[:, None], 0.55 * base + 0.45, base)
            path = Path(tmp) / f"frame_{k:05d}.png"
            scene.render(path, positions[k], radius, rgb, size=MOVIE_SIZE, quality=False)
            images.append(Image.open(path).convert("RGB"))
        images[0].save(out / "deposition_3d.gif", save_all=True, append_images=images[1:],
                       duration=250, loop=0)
        written.append("deposition_3d.gif")
    scene.pipeline.remove_from_scene()
    return written


def write(out: Path, traj, dep) -> tuple[list, str]:
    """The 3D pictures and the movie, or why not; (files, summary line)."""
    from .errors import warn

    reason = unavailable()
    if reason is None:
        try:
            final = np.where(np.isnan(dep.xdep), traj.positions[-1], dep.xdep)
            files = render_deposit(out, traj.times, traj.positions, final, dep.radius, dep.time,
                                   traj.box)
            return files, "rendered with OVITO (Tachyon): " + ", ".join(files)
        except RuntimeError as err:           # e.g. no Vulkan device
            reason = f"OVITO cannot render here: {str(err).splitlines()[0]}"
    warn(f"no 3D pictures: {reason}")
    return [], f"NOT RENDERED: {reason}"
