"""The one reader of the deposition log of fix epd/integrate ("time id radius x y z touched")."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from .errors import AnalyzeError, warn as _warn


@dataclasses.dataclass
class DepositionLog:
    path: Path
    time: np.ndarray
    id: np.ndarray
    radius: np.ndarray
    x: np.ndarray            # (n, 3)
    touched: np.ndarray      # atom id touched, or -1..-6 for an electrode face

    def by_id(self, column: str = "time") -> dict[int, float]:
        """atom id -> its deposition time (or another column: touched, radius)."""
        return dict(zip(self.id.tolist(), getattr(self, column).tolist()))


def read_deposition_log_if_present(path: Path) -> DepositionLog | None:
    """read_deposition_log, or None when the file does not exist (a run that failed early)."""
    return read_deposition_log(path) if Path(path).is_file() else None


def read_deposition_log(path: Path) -> DepositionLog:
    """The deposition log of fix epd/integrate: "# header", then "time id radius x y z touched".

    fix epd/integrate appends to an existing log (a new "#" header per run).  Segments that
    continue each other (a restart: no atom deposited twice) are joined; if atom ids repeat, the
    log holds separate runs and only the last one is used, with a warning.  Of the run used,
    the first event of each atom is kept (ordered by time, then id): one deposition per atom.
    """
    path = Path(path)
    if not path.is_file():
        raise AnalyzeError(f"no such deposition log: {path}")
    try:
        text = path.read_text(errors="replace")
    except OSError as err:
        raise AnalyzeError(f"cannot read {path}: {err.strerror or err}") from None
    segments: list[list[str]] = [[]]
    bad = 0
    for line in text.splitlines():
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            if segments[-1]:
                segments.append([])
            continue
        if len(stripped.split()) != 7:
            bad += 1
            continue
        segments[-1].append(stripped)
    blocks = []
    for seg in segments:
        if not seg:
            continue
        try:
            data = np.loadtxt(seg, dtype=float, ndmin=2)
        except ValueError as err:
            raise AnalyzeError(f"{path}: not a deposition log (time id radius x y z touched): "
                               f"{err}") from None
        blocks.append(data)
    if bad:
        _warn(f"{path}: skipped {bad} malformed line(s) (not 7 columns)")
    if not blocks:
        if bad:
            raise AnalyzeError(f"{path}: not a deposition log: no line has the 7 columns "
                               "time id radius x y z touched")
        data = np.empty((0, 7))
    else:
        data = np.vstack(blocks)
        if len(np.unique(data[:, 1])) != data.shape[0] and len(blocks) > 1:
            _warn(f"{path}: the log holds {len(blocks)} runs (fix epd/integrate appends to an "
                  "existing log) with repeated atom ids: using the last one")
            data = blocks[-1]
    if not np.isfinite(data).all():
        raise AnalyzeError(f"{path}: non-finite numbers in the deposition log")
    data = data[np.lexsort((data[:, 1], data[:, 0]))]
    data = data[np.unique(data[:, 1], return_index=True)[1]]          # first event per atom
    data = data[np.lexsort((data[:, 1], data[:, 0]))]
    return DepositionLog(path, data[:, 0], data[:, 1].astype(int), data[:, 2], data[:, 3:6],
                         data[:, 6].astype(int))
