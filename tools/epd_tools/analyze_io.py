"""CSV output of the analysis tools."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def write_csv(path: Path, header: list[str], rows, fmt: list[str]) -> None:
    with open(path, "w") as out:
        out.write(",".join(header) + "\n")
        for row in rows:
            out.write(",".join("" if (isinstance(v, float) and not np.isfinite(v)) else f % v
                               for f, v in zip(fmt, row)) + "\n")
