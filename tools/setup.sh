#!/usr/bin/env bash
# Sets up the project in place: .venv/ with the pinned Python packages (the LAMMPS wheel with
# MPICH among them), build/epdplugin.so built against the wheel's headers, and the epd-tools
# package, whose `lammps.plugins` entry point puts build/ on LAMMPS_PLUGIN_PATH for .venv/bin/lmp.
# Safe to run again: each step only redoes what is missing or out of date.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
repo=$(pwd)
python=${PYTHON:-python3}

for tool in "$python" cmake g++; do
  command -v "$tool" >/dev/null || { echo "setup: $tool is required (apt-get install $tool)" >&2; exit 1; }
done

if [ ! -x .venv/bin/python ]; then
  "$python" -m venv .venv || {
    echo "setup: '$python -m venv' failed (on Debian: apt-get install python3-venv)" >&2; exit 1; }
fi
.venv/bin/python -m pip install -q --upgrade pip >/dev/null
.venv/bin/python -m pip install -q -r tools/requirements.txt
.venv/bin/python -m pip install -q --no-deps -e tools >/dev/null 2>&1 || .venv/bin/python -m pip install --no-deps -e tools

log=$(mktemp)
site=$(.venv/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
lammps_headers="$site/lammps/include/lammps"
mpi_headers="$repo/.venv/include"
[ -f "$mpi_headers/mpi.h" ] || { echo "setup: mpich wheel headers missing in $mpi_headers" >&2; exit 1; }

# A build folder configured by another generator or against other headers is started afresh.
if [ -f build/CMakeCache.txt ] && ! grep -q "CMAKE_GENERATOR:INTERNAL=Ninja" build/CMakeCache.txt; then
  rm -rf build
fi
cmake -S . -B build -G Ninja -DCMAKE_MAKE_PROGRAM="$repo/.venv/bin/ninja" \
  -DCMAKE_BUILD_TYPE=Release -DLAMMPS_HEADERS="$lammps_headers" -DMPI_HEADERS="$mpi_headers" \
  >"$log" 2>&1 || {
    cat "$log" >&2
    if grep -q Eigen3 "$log"; then
      echo "setup: the Eigen 3 headers are required (on Debian: apt-get install libeigen3-dev)" >&2
    fi
    exit 1
  }
cmake --build build >>"$log" 2>&1 || { tail -50 "$log" >&2; exit 1; }
mv "$log" build/setup.log
echo "setup: $(ls build/epdplugin.so) built; .venv/bin/lmp loads it via the lammps.plugins entry point"
# The LIGGGHTS 3.8 host is optional: CMake builds build/liggghts-epd when LIGGGHTS and Open MPI
# are installed and otherwise says why not; tests/test_liggghts.py is then skipped with that reason.
if [ -x build/liggghts-epd ]; then
  echo "setup: build/liggghts-epd built (LIGGGHTS 3.8 with the EPD styles; Open MPI: mpirun.openmpi)"
else
  absent=()
  for package in liggghts libliggghts-dev openmpi-bin libopenmpi-dev; do
    dpkg -s "$package" >/dev/null 2>&1 || absent+=("$package")
  done
  reason=$(grep -o "LIGGGHTS host skipped: .*" build/setup.log | head -1)
  echo "setup: LIGGGHTS host not built: ${reason:-see build/setup.log}" >&2
  if [ ${#absent[@]} -gt 0 ]; then
    echo "setup: absent Debian packages: ${absent[*]} (apt-get install ${absent[*]}; then run" \
      "this script again); tests/test_liggghts.py skips until then" >&2
  fi
fi
# OVITO's renderer (the 3D pictures of `epd analyze`) needs a Vulkan loader, even in software.
missing=$(.venv/bin/python -c 'from epd_tools import render; print(render.unavailable() or "")')
if [ -n "$missing" ]; then
  echo "setup: 3D pictures unavailable: $missing (epd analyze writes everything else)" >&2
fi
