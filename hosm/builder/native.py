"""The native backend: C source-code FMI 2.0 and FMI 3.0 co-simulation FMUs that need no Python.

For each model whose folder holds ``model.c`` (:func:`hosm.models.names` with backend
``native``) :func:`build` writes ``<build>/native/<Model>.fmu`` (FMI 2.0) or
``<build>/native/fmi3/<Model>.fmu`` (FMI 3.0, ``fmi=3``; :data:`VERSIONS`) with

- ``sources/``: ``all.c`` (one translation unit that includes the rest), the generated
  ``variables.h``, the model's ``model.c`` (the same for both versions), the shared plumbing
  of ``fmu_src/native`` (:data:`SHARED_FILES` and the version's API file, ``hosm_fmi2.c`` or
  ``hosm_fmi3.c``) and the version's headers that fmpy ships. FMI 2.0 lists ``all.c`` under
  ``<SourceFiles>`` of the modelDescription, FMI 3.0 in ``sources/buildDescription.xml``,
  so ``fmpy compile`` (or any tool that builds source FMUs) makes the binary for another
  platform;
- ``binaries/<folder>/<Model>.<so|dll|dylib>`` for each platform asked for
  (:mod:`hosm.builder.platforms`: FMI 2.0's ``linux64``, ``aarch64-linux``, ``win64``, and
  ``darwin64`` with one universal x86_64 + arm64 file; FMI 3.0's platform tuples), compiled
  by zig with :data:`hosm.builder.platforms.CFLAGS` (only the fmiN functions are exported:
  ``-fvisibility=hidden`` and ``FMIN_Export``);
- ``modelDescription.xml`` (:func:`hosm.builder.model_description.fmi2_cosimulation`,
  :func:`~hosm.builder.model_description.fmi3_cosimulation`).

One interface, two backends: ``variables.h`` (value references, types, start values) and
the modelDescription come from the model's ``interface.csv``, the table the pythonfmu FMU
registers its variables from, in the same order, so the value references are the pythonfmu
FMU's. An output's start value is the hosm_core component's output at the parameter
defaults, as in the pythonfmu build.

Reproducible (:mod:`hosm.builder.common`): the GUID (FMI 3.0: the instantiation token) is a
digest of the FMI version, the sources, table,
manifest, output starts, the compiler's version, flags and platform table, and this build's
own code, and not of which platforms were asked for: a platform's binary is the same in an
FMU built for it alone (``--platforms host``) as in one built for all. zig's output is
deterministic (:mod:`hosm.builder.platforms`), so two builds are byte-identical.
"""
import shutil
import tempfile
import zipfile
from pathlib import Path
from typing import NamedTuple

from hosm_core.interface import check_flags, expected

from .. import models
from . import native_tables
from . import cache, fmu_docs, model_description, platforms as _platforms
from .common import (model_names, FMU_SRC, BuildError, Digest, fmu_dir, folder_entries, up_to_date,
                     validate, write_zip)

SHARED = FMU_SRC / "native"
#: the plumbing both FMI versions compile (beside the version's API file)
SHARED_FILES = ("hosm_model.h", "hosm_pymath.c", "hosm_powers.c", "hosm_zoh.c", "hosm_noise.c",
                "hosm_differentiator.c", "hosm_implicit.c", "hosm_cosim.c")
GENERATOR = "hosm.builder.native"
#: the modelDescription's generationTool: a tool name (the cross-check tree's tool folder),
#: kept as the FMUs have always declared it
TOOL = "hosm.native"


class Version(NamedTuple):
    """What differs between the FMI versions of a native FMU (the binaries folders come from
    :mod:`hosm.builder.platforms`)."""

    fmi: int
    api: str          # the version's plumbing in fmu_src/native
    headers: tuple    # the standard's headers (fmpy/c-code)
    subdir: str       # the FMUs' folder under <build>/native ("": native itself)


#: FMI version -> :class:`Version`
VERSIONS = {
    2: Version(2, "hosm_fmi2.c", ("fmi2Functions.h", "fmi2FunctionTypes.h",
                                  "fmi2TypesPlatform.h"), ""),
    3: Version(3, "hosm_fmi3.c", ("fmi3Functions.h", "fmi3FunctionTypes.h",
                                  "fmi3PlatformTypes.h"), "fmi3"),
}
FMI_HEADERS = VERSIONS[2].headers

#: the platforms of ``hosm build`` (``--platforms``; :func:`hosm.builder.platforms.select`)
DEFAULT_PLATFORMS = "all"


class NativeBuildError(BuildError):
    """A native FMU could not be generated, compiled or validated."""


def version(fmi):
    """The :class:`Version` of FMI version ``fmi``.

    Parameters
    ----------
    fmi : int
        2 or 3.
    """
    if fmi not in VERSIONS:
        raise NativeBuildError(f"fmi = {fmi!r}: expected one of {', '.join(map(str, VERSIONS))}")
    return VERSIONS[fmi]


def fmi_headers_dir():
    """fmpy's copy of the FMI 2.0 and 3.0 headers (``fmpy/c-code``)."""
    import fmpy
    return Path(fmpy.__file__).resolve().parent / "c-code"


def output_starts(model):
    """name -> start value of each output: the component's outputs at the parameter defaults.

    Parameters
    ----------
    model : str
        A model name.
    """
    return {k: float(v) for k, v in models.component(model)().outputs().items()}


def _c_double(x):
    x = float(x)
    if x != x:
        return "NAN"
    if x in (float("inf"), float("-inf")):
        return "HUGE_VAL" if x > 0 else "(-HUGE_VAL)"
    return x.hex()


def _c_string(s):
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def rows(model):
    """(variable, start) in value-reference order; an output's start from the component.

    Parameters
    ----------
    model : str
        A model name.
    """
    starts = output_starts(model)
    return [(v, float(starts[v.name] if v.causality == "output" else v.start))
            for v in models.variables(model)]


def variables_h(model, guid):
    """The generated C variable table of ``model`` (value reference = row index).

    Parameters
    ----------
    model : str
        A model name.
    guid : str
        The FMU's GUID (compiled in: FMU state bytes name their build).
    """
    table = rows(model)
    lines = [f"/* Generated by {GENERATOR} from fmu_src/{model}/interface.csv: do not edit. */",
             "#ifndef HOSM_VARIABLES_H", "#define HOSM_VARIABLES_H", "",
             '#include "hosm_model.h"', "",
             f"#define HOSM_MODEL_NAME {_c_string(model)}",
             f"#define HOSM_GUID {_c_string(guid)}",
             f"#define HOSM_N_VARS {len(table)}",
             f"#define HOSM_N_TUNABLE {sum(v.variability == 'tunable' for v, _ in table)}",
             "", "enum {"]
    lines += [f"    VR_{v.name} = {i}," for i, (v, _) in enumerate(table)]
    lines += ["};", "", "static const hosm_var HOSM_VARS[HOSM_N_VARS] = {"]
    caus = {"parameter": "HOSM_PARAMETER", "input": "HOSM_INPUT", "output": "HOSM_OUTPUT"}
    kind = {"Real": "HOSM_REAL", "Integer": "HOSM_INTEGER", "Boolean": "HOSM_BOOLEAN"}
    var = {"fixed": "HOSM_FIXED", "tunable": "HOSM_TUNABLE", "continuous": "HOSM_CONTINUOUS"}
    for v, start in table:
        lines.append(f"    {{{_c_string(v.name)}, {caus[v.causality]}, {kind[v.type]}, "
                     f"{var[v.variability]}, {_c_double(start)}}},  /* {start!r} */")
    lines += ["};", ""] + _checks_table(table) + ["", "#endif", ""]
    return "\n".join(lines)


def _checks_table(table):
    """The C check table: one row per parameter, then per input, that has a rule (its
    :func:`hosm_core.interface.check_flags`, an Integer's bounds, and the rule in the words
    of :func:`hosm_core.interface.expected`), closed by an empty row (C has no empty
    array)."""
    rows = {c: [v for v, _ in table if v.causality == c and check_flags(v)]
            for c in ("parameter", "input")}
    names = {1: "HOSM_FINITE", 2: "HOSM_POSITIVE", 4: "HOSM_NONNEGATIVE", 8: "HOSM_NONZERO",
             16: "HOSM_MIN", 32: "HOSM_MAX"}
    lines = ["/* the single-variable checks of interface.csv (check, min, max), run by the",
             "   plumbing: the parameters' before model_setup and model_tune, the inputs' before",
             "   each model_step */",
             f"#define HOSM_N_PARAMETER_CHECKS {len(rows['parameter'])}",
             f"#define HOSM_N_CHECKS {len(rows['parameter']) + len(rows['input'])}", "",
             "static const hosm_check HOSM_CHECKS[HOSM_N_CHECKS + 1] = {"]
    for v in rows["parameter"] + rows["input"]:
        bits = check_flags(v)
        flags = " | ".join(name for bit, name in names.items() if bits & bit)
        lo = repr(float(v.min)) if v.type == "Integer" and v.min is not None else "0.0"
        hi = repr(float(v.max)) if v.type == "Integer" and v.max is not None else "0.0"
        lines.append(f"    {{VR_{v.name}, {flags}, {lo}, {hi}, {_c_string(expected(v))}}},")
    lines += ["    {0, 0, 0.0, 0.0, NULL}", "};"]
    return lines


def all_c(model, fmi=2):
    """The generated ``all.c`` of ``model``: the one translation unit that includes the rest.

    Parameters
    ----------
    model : str
        A model name with a native FMU.
    fmi : int
        The FMI version (2 or 3): which API file it includes.
    """
    v = version(fmi)
    return "\n".join([
        f"/* Generated by {GENERATOR}: the one translation unit of the native FMI {fmi}.0 "
        f"{model} FMU. */",
        f"/* the standard headers must not prefix the fmi{fmi} names of a shared library */",
        f"#undef FMI{fmi}_FUNCTION_PREFIX",
        '#include "variables.h"',
        '#include "hosm_pymath.c"',
        '#include "hosm_powers.c"',
        '#include "hosm_zoh.c"',
        '#include "hosm_noise.c"',
        '#include "hosm_differentiator.c"',
        '#include "hosm_implicit.c"',
        '#include "model.c"',
        f'#include "{v.api}"', ""])


def description(model):
    """The native FMU's ``description``: the manifest's, marked "(native C)".

    Parameters
    ----------
    model : str
        A model name.
    """
    return models.get(model).description + " (native C)"


def _inputs(model, fmi=2):
    """(path inside sources/, source file) of the files copied into the FMU's sources/."""
    v = version(fmi)
    files = [(f, SHARED / f) for f in SHARED_FILES + (v.api,)]
    files.append(("model.c", models.get(model).model_c))
    files += [(h, fmi_headers_dir() / h) for h in v.headers]
    return files


def guid(model, fmi=2):
    """The GUID (FMI 3.0: instantiation token) of the native FMU ``model``: a digest of
    everything that decides it.

    Parameters
    ----------
    model : str
        A model name with ``model.c``.
    fmi : int
        The FMI version (2 or 3).
    """
    m = models.get(model)
    d = Digest(_platforms.describe())
    d.add("fmi", str(version(fmi).fmi))
    for own in (Path(__file__), Path(model_description.__file__), Path(_platforms.__file__)):
        d.add(own.name, own.read_bytes())
    d.add("interface.csv", m.table.read_bytes())
    d.add("description", description(model))
    d.add("output starts", repr(sorted(output_starts(model).items())))
    d.add("checks", "\n".join(_checks_table(rows(model))))  # the rules' words: hosm_core
    for rel, src in _inputs(model, fmi):
        d.add(rel, src.read_bytes())
    d.add(native_tables.FILE, native_tables.laws_h())
    d.add(fmu_docs.INDEX, fmu_docs.page(model, "native"))
    return d.guid()


def write_sources(model, folder, guid_=None, fmi=2):
    """Write the FMU's ``sources/`` content into ``folder``; return the file names.

    Parameters
    ----------
    model : str
        A model name with ``model.c``.
    folder : str or Path
        The ``sources/`` folder to fill.
    guid_ : str, optional
        The GUID (default: :func:`guid` of the model).
    fmi : int
        The FMI version (2 or 3; FMI 3.0 adds ``buildDescription.xml``).
    """
    guid_ = guid_ or guid(model, fmi)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for rel, src in _inputs(model, fmi):
        shutil.copyfile(src, folder / rel)
    (folder / "variables.h").write_text(variables_h(model, guid_), encoding="utf-8")
    (folder / native_tables.FILE).write_text(native_tables.laws_h(), encoding="utf-8")
    (folder / "all.c").write_text(all_c(model, fmi), encoding="utf-8")
    if fmi == 3:
        (folder / "buildDescription.xml").write_bytes(
            model_description.fmi3_build_description(model))
    return sorted(p.name for p in folder.iterdir())


def model_description_xml(model, guid_, fmi=2):
    """The modelDescription.xml of the native FMU ``model`` in FMI version ``fmi``.

    Parameters
    ----------
    model : str
        The model name.
    guid_ : str
        Its GUID (FMI 3.0: instantiation token), :func:`guid`.
    fmi : int
        2 or 3.
    """
    write = (model_description.fmi2_cosimulation if fmi == 2
             else model_description.fmi3_cosimulation)
    return write(model, guid_, description(model), rows(model), TOOL)


def platforms_in(path, model, fmi=2):
    """The platform keys the FMU at ``path`` has a binary for (an empty set if unreadable).

    Parameters
    ----------
    path : str or Path
        A native FMU.
    model : str
        Its model identifier (the binaries' name).
    fmi : int
        Its FMI version (which folder names its binaries have).
    """
    try:
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
            have = set()
            for p in _platforms.PLATFORMS.values():
                folder = p.fmi2_folder if fmi == 2 else p.fmi3_folder
                entry = f"binaries/{folder}/{model}{p.suffix}"
                if entry not in names:
                    continue
                if _platforms.holds(p, z.read(entry)):
                    have.add(p.key)
            return have
    except (OSError, zipfile.BadZipFile):
        return set()


def build_one(model, target, platforms=DEFAULT_PLATFORMS, fmi=2):
    """Generate, compile (for ``platforms``), zip and validate the native FMU ``model`` at
    ``target``.

    Parameters
    ----------
    model : str
        A model name with ``model.c``.
    target : str or Path
        The .fmu file to write.
    platforms : str or sequence of str
        As :func:`build` takes them.
    fmi : int
        The FMI version (2 or 3).
    """
    guid_ = guid(model, fmi)
    chosen = _platforms.select(platforms)
    with tempfile.TemporaryDirectory(prefix=f"hosm_native_{model}_") as work:
        root = Path(work) / "fmu"
        write_sources(model, root / "sources", guid_, fmi)
        (root / "modelDescription.xml").write_bytes(model_description_xml(model, guid_, fmi))
        entries = folder_entries(root)
        try:
            entries.update(_platforms.binaries(root / "sources", model, chosen,
                                               fmi_version=fmi))
        except _platforms.PlatformError as exc:
            raise NativeBuildError(f"{model}: {exc}") from None
        entries.update(fmu_docs.entries(model, "native"))
        write_zip(entries, target)
    try:
        validate(target)
    except BuildError as exc:
        raise NativeBuildError(str(exc)) from None
    return target


def build(build_dir=None, names=None, force=False, quiet=False, platforms=DEFAULT_PLATFORMS,
          fmi=2):
    """Build the native FMUs of FMI version ``fmi`` that are missing or stale into
    ``<build_dir>/native`` (FMI 2.0) or ``<build_dir>/native/fmi3`` (FMI 3.0).

    Parameters
    ----------
    build_dir : str or Path or None
        The build folder (None: the default); the FMUs go to its ``native/``.
    names : iterable of str, optional
        Model names (default: every model with ``model.c``).
    force : bool
        Rebuild even when up to date, and not from the FMU cache
        (:mod:`hosm.builder.cache`; the new build replaces the cached one).
    quiet : bool
        Print nothing.
    platforms : str or sequence of str
        The platforms to carry binaries for (:func:`hosm.builder.platforms.select`: ``"all"``,
        ``"host"``, platform keys or FMI 2.0 folder names). An FMU with the current GUID and
        a binary for each of them is up to date (it may have more).
    fmi : int
        The FMI version (2 or 3).

    Returns
    -------
    dict
        model name -> Path of the .fmu file.
    """
    names = model_names(names, "native")
    try:
        wanted = [p.key for p in _platforms.select(platforms)]
    except _platforms.PlatformError as exc:
        raise NativeBuildError(str(exc)) from None
    version(fmi)
    dest = fmu_dir(build_dir, "native", fmi)
    dest.mkdir(parents=True, exist_ok=True)
    label = "native" if fmi == 2 else f"native, FMI {fmi}.0"
    paths = {}
    for name in names:
        target = dest / f"{name}.fmu"
        guid_ = guid(name, fmi)
        if (not force and up_to_date(target, guid_)
                and set(wanted) <= platforms_in(target, name, fmi)):
            if not quiet:
                print(f"{name} ({label}): up to date ({target})")
        else:
            key = cache.key(name, guid_, "native", f"fmi{fmi}", *wanted)
            how = cache.provide(key, guid_, target,
                                lambda t, name=name: build_one(name, t, wanted, fmi),
                                force=force)
            if not quiet:
                print(f"{name} ({label}): built {target} ({', '.join(wanted)})"
                      + (" (a copy from the FMU cache)" if how == "cached" else ""))
        paths[name] = target
    return paths
