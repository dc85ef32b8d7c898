#!/usr/bin/env bash
# Install the independent co-simulation masters used by hosm/toolchains/libcosim.py and ecos.py:
#   - libcosimpy (Open Simulation Platform's libcosim, Python wrapper), from PyPI
#   - ecospy (Ecos: Python API and the `ecos` command-line tool), from PyPI
#   - PyPI's tbb, whose wheel puts libtbb.so.12 (linked by ecospy's libecosc.so and its
#     `ecos` binary) into <venv>/lib, and PyPI's patchelf, which gives those two files a
#     run path ($ORIGIN-relative) to <venv>/lib. So they find libtbb.so.12 by themselves:
#     `import ecospy` and `env -i .../ecos` work with no LD_LIBRARY_PATH, no preload, no
#     system libtbb12. No root, no apt.
# Idempotent and non-interactive: pip runs only when a pinned version is not already
# installed. Set PYTHON to use another interpreter than the project's .venv.
set -euo pipefail

LIBCOSIMPY_VERSION=0.0.6
ECOSPY_VERSION=0.7.2
TBB_VERSION=2023.2.0
PATCHELF_VERSION=0.17.2.4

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
[ "$(installed_version patchelf)" = "$PATCHELF_VERSION" ] || want+=("patchelf==$PATCHELF_VERSION")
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

# 3. a run path from ecospy's ELF files to <venv>/lib, where tbb's wheel put libtbb.so.12
#    (relative to the file, so the venv may move; idempotent: patchelf sets, not appends)
TBB_LIB="$("$PY" -c 'import sys; print(sys.prefix)')/lib"
PATCHELF="$(dirname "$PY")/patchelf"
for elf in "$BIN/ecos" "$BIN/libecosc.so"; do
    rel="$("$PY" -c 'import os, sys; print(os.path.relpath(sys.argv[1], os.path.dirname(sys.argv[2])))' "$TBB_LIB" "$elf")"
    "$PATCHELF" --set-rpath "\$ORIGIN/$rel" "$elf"
done

# 4. check, in a clean environment, that both load and that the CLI runs: nothing but the
#    run path finds libtbb.so.12
env -i PATH=/usr/bin:/bin "$PY" -c 'import importlib.metadata as m
import libcosimpy.CosimExecution, ecospy
print("install_external_masters: libcosimpy", m.version("libcosimpy"), "| ecospy", m.version("ecospy"),
      "| tbb", m.version("tbb"), "| ecos library", ecospy.EcosLib.version())'
echo "install_external_masters: ecos CLI $(env -i PATH=/usr/bin:/bin "$BIN/ecos" --version)"
