#!/usr/bin/env bash
# Install the independent co-simulation masters used by hosm/toolchains/masters.py:
#   - libcosimpy (Open Simulation Platform's libcosim, Python wrapper), from PyPI
#   - ecospy (Ecos: Python API and the `ecos` command-line tool), from PyPI
#   - PyPI's tbb, whose wheel puts libtbb.so.12 (linked by ecospy's libecosc.so and its
#     `ecos` binary) into <venv>/lib; hosm.toolchains.masters preloads it for the library
#     and puts <venv>/lib on LD_LIBRARY_PATH for the binary. No root, no apt.
# Idempotent and non-interactive: pip runs only when a pinned version is not already
# installed. Set PYTHON to use another interpreter than the project's .venv.
set -euo pipefail

LIBCOSIMPY_VERSION=0.0.6
ECOSPY_VERSION=0.7.2
TBB_VERSION=2023.2.0

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PY="${PYTHON:-$ROOT/.venv/bin/python}"
if [ ! -x "$PY" ]; then
    echo "install_external_masters: no Python at $PY (create the venv or set PYTHON)" >&2
    exit 1
fi

# 1. pinned Python packages
installed_version() {
    "$PY" -c 'import sys, importlib.metadata as m
try:
    print(m.version(sys.argv[1]))
except m.PackageNotFoundError:
    pass' "$1"
}
want=()
[ "$(installed_version libcosimpy)" = "$LIBCOSIMPY_VERSION" ] || want+=("libcosimpy==$LIBCOSIMPY_VERSION")
[ "$(installed_version ecospy)" = "$ECOSPY_VERSION" ] || want+=("ecospy==$ECOSPY_VERSION")
[ "$(installed_version tbb)" = "$TBB_VERSION" ] || want+=("tbb==$TBB_VERSION")
if [ "${#want[@]}" -gt 0 ]; then
    echo "install_external_masters: pip install ${want[*]}"
    "$PY" -m pip install --disable-pip-version-check --no-input -q "${want[@]}"
fi

# 2. the ecospy wheel ships its Linux binaries without the execute bit
BIN="$("$PY" -c 'import importlib.util, pathlib
spec = importlib.util.find_spec("ecospy")
print(pathlib.Path(list(spec.submodule_search_locations)[0]) / "binaries")')"
for exe in "$BIN/ecos" "$BIN/proxyfmu"; do
    if [ -f "$exe" ] && [ ! -x "$exe" ]; then chmod +x "$exe"; fi
done

# 3. check that both load (with libtbb.so.12 from tbb, as hosm.toolchains.masters loads it)
#    and that the CLI runs
TBB_LIB="$("$PY" -c 'import sys; print(sys.prefix)')/lib"
"$PY" -c 'import ctypes, sys, importlib.metadata as m
ctypes.CDLL(sys.argv[1] + "/libtbb.so.12", mode=ctypes.RTLD_GLOBAL)
import libcosimpy.CosimExecution, ecospy
print("install_external_masters: libcosimpy", m.version("libcosimpy"), "| ecospy", m.version("ecospy"),
      "| tbb", m.version("tbb"), "| ecos library", ecospy.EcosLib.version())' "$TBB_LIB"
echo "install_external_masters: ecos CLI $(LD_LIBRARY_PATH="$TBB_LIB${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}" "$BIN/ecos" --version)"
