"""Where the LAMMPS wheel finds epdplugin.so (entry point group `lammps.plugins`).

The wheel's `lmp` wrapper and `import lammps` call plugin_dir() on every start and prepend the
result to LAMMPS_PLUGIN_PATH, so it stays trivial: the build folder of this checkout, or
$EPD_PLUGIN_DIR when set.
"""

import os
from pathlib import Path


def plugin_dir() -> str:
    return os.environ.get("EPD_PLUGIN_DIR") or str(Path(__file__).resolve().parents[2] / "build")
