"""The FMI cross-check package: the project's FMUs laid out as the FMI cross-check repository
expects, each with a reference result computed in process on a defined input signal (the
``[crosscheck]`` of each model's ``model.toml``), the checks of ``fmpy.cross_check`` run on
such a tree (:func:`run_cross_check`), and ``hosm crosscheck`` (:func:`crosscheck`).

References
----------
Modelica Association, "FMI Cross-Check Rules" (the vendor-tree layout).
"""
import shutil
import warnings
from pathlib import Path

import numpy as np

from hosm_core.closed_loop import step_count

from .. import models

from .common import ExternalMasterError, ToolchainError, step_times

__all__ = ["write_cross_check_tree", "run_cross_check", "cross_check_models",
           "cross_check_reference", "write_cross_check", "crosscheck"]



def _write_cross_check_csv(path, data, order):
    cols = [np.asarray(data[name]) for name in order]
    length = {len(c) for c in cols}
    if len(length) != 1:
        raise ExternalMasterError(f"{path.name}: columns of different lengths "
                                  f"{dict(zip(order, map(len, cols)))}")
    with open(path, "w", newline="") as f:
        f.write(",".join(order) + "\n")
        for row in zip(*cols):
            f.write(",".join(_csv_literal(x) for x in row) + "\n")


def _csv_literal(x):
    if isinstance(x, (bool, np.bool_)):
        return "1" if x else "0"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    return repr(float(x))


def write_cross_check_tree(root, tool_name, tool_version, model_name, fmu_path, ref, start,
                           stop, step, inputs=None, *, rel_tol=1e-4, readme=None):
    """Lay out one FMU as an FMI cross-check test FMU (FMI 2.0, co-simulation, linux64).

    Writes ``<root>/fmus/2.0/cs/linux64/<tool_name>/<tool_version>/<model_name>/`` with
    ``<model_name>.fmu``, ``<model_name>_ref.csv``, ``<model_name>_ref.opt``,
    ``<model_name>_in.csv`` (when ``inputs`` is given) and ``ReadMe.md``.

    Parameters
    ----------
    root : path-like
        Root of the vendor tree (it holds ``fmus/``; results would go to ``results/``).
    tool_name, tool_version : str
        The exporting tool and its version (path segments, for example ``"PythonFMU"``
        and ``"0.7.0"``).
    model_name : str
        Model name; the FMU is copied to ``<model_name>.fmu``.
    fmu_path : path-like
        The FMU to copy.
    ref : dict of str to array-like
        Reference results: ``"time"`` plus output variable names of the FMU (plain FMU
        names, no instance prefix).
    start, stop, step : float
        ``StartTime``, ``StopTime`` and ``StepSize`` of the ``_ref.opt`` file.
    inputs : dict of str to array-like, optional
        ``"time"`` plus input variable names; required when the FMU has inputs.
    rel_tol : float, optional
        ``RelTol`` of the ``_ref.opt`` file, by default 1e-4.
    readme : str, optional
        Text of ``ReadMe.md``; by default a short description of the files.

    Returns
    -------
    pathlib.Path
        The model folder.
    """
    from fmpy import read_model_description

    fmu_path = Path(fmu_path)
    md = read_model_description(str(fmu_path), validate=False)
    if md.coSimulation is None:
        raise ExternalMasterError(f"{fmu_path}: not a co-simulation FMU")
    causality = {v.name: v.causality for v in md.modelVariables}
    has_inputs = any(c == "input" for c in causality.values())
    for label, data, want in (("ref", ref, "output"), ("inputs", inputs, "input")):
        if data is None:
            continue
        if "time" not in data:
            raise ExternalMasterError(f"{label}: expected a 'time' column")
        for name in data:
            if name != "time" and causality.get(name) != want:
                raise ExternalMasterError(
                    f"{label}[{name!r}]: expected an {want} variable of {md.modelName} "
                    f"(causality {causality.get(name, 'not found')})")
    if len(ref) < 2:
        raise ExternalMasterError("ref: expected 'time' and at least one output")
    if has_inputs and inputs is None:
        raise ExternalMasterError(f"{md.modelName} has inputs: the cross-check rules require "
                                  f"{model_name}_in.csv (pass inputs)")
    if not (float(start) < float(stop)) or not (0.0 < float(step) <= float(stop) - float(start)):
        raise ExternalMasterError(f"start, stop, step = {start!r}, {stop!r}, {step!r}: expected "
                                  f"start < stop and 0 < step <= stop - start")

    model_dir = (Path(root) / "fmus" / "2.0" / "cs" / "linux64" / tool_name / tool_version
                 / model_name)
    model_dir.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(fmu_path, model_dir / f"{model_name}.fmu")
    _write_cross_check_csv(model_dir / f"{model_name}_ref.csv", ref,
                           ["time"] + [k for k in ref if k != "time"])
    if inputs is not None:
        _write_cross_check_csv(model_dir / f"{model_name}_in.csv", inputs,
                               ["time"] + [k for k in inputs if k != "time"])
    (model_dir / f"{model_name}_ref.opt").write_text(
        f"StartTime,{float(start)!r}\nStopTime,{float(stop)!r}\nStepSize,{float(step)!r}\n"
        f"RelTol,{float(rel_tol)!r}\n")
    if readme is None:
        readme = (f"# {model_name}\n\nFMI 2.0 co-simulation FMU exported by {tool_name} "
                  f"{tool_version} for linux64.\n\n"
                  f"- `{model_name}.fmu`: the FMU ({md.description or md.modelName})\n"
                  f"- `{model_name}_ref.csv`: reference results of "
                  f"{', '.join(k for k in ref if k != 'time')}\n"
                  f"- `{model_name}_ref.opt`: StartTime {start}, StopTime {stop}, "
                  f"StepSize {step}, RelTol {rel_tol}\n"
                  + (f"- `{model_name}_in.csv`: input signals\n" if inputs is not None else ""))
    (model_dir / "ReadMe.md").write_text(readme)
    return model_dir


def run_cross_check(root, *, simulate=True):
    """Validate every test FMU of a cross-check tree with ``fmpy.cross_check``.

    For each folder ``<root>/fmus/<fmi>/<type>/<platform>/<tool>/<version>/<model>`` this
    runs ``fmpy.cross_check.validate_vendor_repo.validate_test_fmu`` (file sizes, model
    description, FMI version and type, ``_ref.opt``, CSV headers against the FMU's
    variables) and, when ``simulate``, simulates the FMU with ``fmpy.simulate_fmu``
    (``output_interval = StepSize``, inputs from ``_in.csv``) and checks the result against
    ``_ref.csv`` with ``fmpy.cross_check.validate_result`` (the cross-check's band test).
    It needs numpy and scipy; it draws no plots, so neither plotly nor kaleido is used.

    Parameters
    ----------
    root : path-like
        Root of the vendor tree (the folder that holds ``fmus/``).
    simulate : bool, optional
        Also simulate and compare with the reference, by default True.

    Returns
    -------
    dict of str to dict
        Model name (``tool/version/model`` when a name repeats) ->
        ``{"passed": bool, "messages": list of str, "path": str}``.

    Notes
    -----
    fmpy 0.3.32's own runner, ``python -m fmpy.cross_check --fmus_dir DIR --simulate
    --result_dir OUT``, validates the same way but also draws ``result.png`` per model
    with plotly's ``write_image``, which needs ``kaleido>=1`` (itself driving a Chrome or
    Chromium); without it the runner stops with a RuntimeError after the first model.
    ``fmpy.cross_check.validate_result`` imports ``scipy.ndimage.filters``, a deprecated
    alias that SciPy 2.0 removes (its DeprecationWarning is silenced here).
    """
    from fmpy import simulate_fmu
    from fmpy.cross_check import validate_result
    from fmpy.cross_check.validate_vendor_repo import read_csv, validate_test_fmu
    from fmpy.util import read_ref_opt_file

    fmus_dir = Path(root) / "fmus"
    if not fmus_dir.is_dir():
        raise ExternalMasterError(f"{fmus_dir}: no such folder")
    model_dirs = sorted(p for p in fmus_dir.glob("*/*/*/*/*/*") if p.is_dir())
    names = [p.name for p in model_dirs]
    report = {}
    for model_dir in model_dirs:
        model = model_dir.name
        key = model if names.count(model) == 1 else "/".join(model_dir.parts[-3:])
        messages = list(validate_test_fmu(str(model_dir)))
        if simulate and not messages:
            try:
                opts = read_ref_opt_file(str(model_dir / f"{model}_ref.opt"))
                reference = read_csv(str(model_dir / f"{model}_ref.csv"))
                in_csv = model_dir / f"{model}_in.csv"
                result = simulate_fmu(str(model_dir / f"{model}.fmu"), validate=False,
                                      start_time=opts["StartTime"], stop_time=opts["StopTime"],
                                      output_interval=opts["StepSize"],
                                      input=read_csv(str(in_csv)) if in_csv.is_file() else None,
                                      output=list(reference.dtype.names[1:]))
                with warnings.catch_warnings():  # fmpy imports scipy.ndimage.filters
                    warnings.simplefilter("ignore", DeprecationWarning)
                    problem = validate_result(result=result, reference=reference,
                                              t_start=opts["StartTime"], t_stop=opts["StopTime"])
                if problem:
                    messages.append(problem)
            except Exception as exc:  # a failed simulation is a failed check
                messages.append(f"simulation failed: {type(exc).__name__}: {exc}")
        report[key] = {"passed": not messages, "messages": messages, "path": str(model_dir)}
    return report


# --------------------------------------------------------------------------------------
# the project's FMUs
# --------------------------------------------------------------------------------------

def cross_check_models(backend="python"):
    """The models that declare a cross-check experiment (``[crosscheck]`` in their
    ``model.toml``) and have an FMU in ``backend``."""
    return [m for m in models.names(backend) if models.get(m).crosscheck is not None]


def _tool_of(fmu_path):
    """``("PythonFMU", "0.7.0")`` from the FMU's generationTool."""
    from fmpy import read_model_description
    tool = read_model_description(str(fmu_path), validate=False).generationTool or "unknown"
    name, _, version = tool.rpartition(" ")
    return (name or version or "unknown").replace(" ", "_"), (version if name else "unknown")


def cross_check_reference(model):
    """The cross-check reference of ``model``, computed in process on ``hosm_core``.

    The component (the code the FMU bundles) with its default parameters steps from
    ``t_k = k h`` by ``h_k = (k + 1) h - k h`` (what ``fmpy.simulate_fmu`` passes) with
    the inputs sampled at ``t_k``: the FMU run by ``fmpy.simulate_fmu`` on the
    ``_in.csv`` gives the same numbers bit for bit (the tests check it).

    Returns
    -------
    ref, inputs : dict of str to numpy.ndarray
        ``"time"`` plus the outputs of the model's ``[crosscheck]`` (``k = 0 .. n``, sample 0
        after initialization) and ``"time"`` plus every input of the model.
    opts : dict
        ``start``, ``stop``, ``step``.
    """
    if model not in cross_check_models():
        raise ToolchainError(f"model {model!r}: expected one of "
                             f"{', '.join(cross_check_models())}")
    case = models.get(model).crosscheck
    n = step_count(case["step"], case["stop"])
    t = np.arange(n + 1) * case["step"]
    tk, hk = step_times("fmpy", case["step"], n)
    signals = models.get(model).input_signals(t)
    comp = models.component(model)()
    missing = set(comp.INPUTS) - set(signals)
    if missing:
        raise ToolchainError(f"{model}: the cross-check inputs lack {sorted(missing)}")
    ref = {"time": t, **{name: np.empty(n + 1) for name in case["outputs"]}}
    outputs = comp.outputs()
    for name in case["outputs"]:
        ref[name][0] = outputs[name]
    for k in range(n):
        outputs = comp.do_step(float(tk[k]), float(hk[k]),
                               {name: float(signals[name][k]) for name in comp.INPUTS})
        for name in case["outputs"]:
            ref[name][k + 1] = outputs[name]
    return ref, {"time": t, **signals}, {"start": 0.0, "stop": case["stop"], "step": case["step"]}


#: what a host needs to run each backend's FMU (the cross-check ReadMe's last section)
_RUNNING = {
    "python": "pythonfmu FMUs run Python inside the importer: the host needs CPython 3.11 "
              "(libpython3.11 preloaded in a non-Python importer, PYTHONHOME and PYTHONPATH "
              "set) and numpy >= 1.26 importable; pythonfmu's runtime is bundled in "
              "resources/. See the README of the hosm project, section Independent masters "
              "and tool chains.\n",
    "native": "A C source-code FMU: the host needs nothing but the FMU (the linux64 binary "
              "links libc and libm only). sources/ holds all.c and what it includes, listed "
              "under <SourceFiles> in the modelDescription, so `fmpy compile` (or any tool "
              "that builds source FMUs) makes the binary for another platform. Its numbers "
              "equal those of the pythonfmu FMU of the same name bit for bit.\n",
}


def _cross_check_readme(model, tool, version, opts, backend="python"):
    case = models.get(model).crosscheck
    inputs = ", ".join(sorted(case["inputs"]))
    return (f"# {model}\n\n"
            f"FMI 2.0 co-simulation FMU of the hosm project (Levant's sliding-mode control, "
            f"IEEE TAC 46(9), 2001), exported by {tool} {version} for linux64.\n\n"
            f"## Experiment\n\n{case['text']}\n\n"
            f"- Default parameters (the cross-check sets none); StartTime {opts['start']:g}, "
            f"StopTime {opts['stop']:g}, fixed communication step {opts['step']:g} s.\n"
            f"- `{model}_in.csv`: {inputs}, sampled at every communication point; the FMU "
            f"cannot interpolate inputs (canInterpolateInputs = false), so each sample is held "
            f"over its step.\n"
            f"- `{model}_ref.csv`: {', '.join(case['outputs'])} at every communication point "
            f"(the row at t holds the outputs after the step that ended at t; t = 0: after "
            f"initialization), computed by the FMU's own numerical core in process and equal "
            f"to `fmpy.simulate_fmu` (output_interval = StepSize) bit for bit.\n\n"
            f"## Running it\n\n" + _RUNNING[backend])


def write_cross_check(out_root, build_dir, backend="python"):
    """Write the FMI cross-check tree of every project FMU of ``backend``.

    For each model with a cross-check experiment (:func:`cross_check_models`) this writes
    ``<out_root>/fmus/2.0/cs/linux64/<tool>/<version>/<Model>/`` (tool and version from
    the FMU's generationTool, e.g. ``PythonFMU/0.7.0``) with ``<Model>.fmu``,
    ``<Model>_ref.csv`` (:func:`cross_check_reference`), ``<Model>_ref.opt``,
    ``<Model>_in.csv`` and ``ReadMe.md``. The native FMUs (``backend="native"``, tool
    ``hosm.native``, version the project's) go beside the pythonfmu ones in the same tree,
    with the same references.

    Parameters
    ----------
    out_root : path-like
        Root of the vendor tree (it gets ``fmus/``).
    build_dir : path-like
        The build folder: the FMUs are ``<build_dir>/<Model>.fmu`` (python) or
        ``<build_dir>/native/<Model>.fmu`` (native; :func:`hosm.backends.fmu_dir`).
    backend : {"python", "native"}

    Returns
    -------
    dict of str to pathlib.Path
        Model name -> its folder.
    """
    from ..backends import fmu_dir
    build_dir = fmu_dir(build_dir, backend)
    written = {}
    for model in cross_check_models(backend):
        fmu = build_dir / f"{model}.fmu"
        if not fmu.is_file():
            raise ToolchainError(f"{fmu}: no such FMU (build it with `hosm build`)")
        tool, version = _tool_of(fmu)
        if version == "unknown" and tool == "hosm.native":  # its generationTool has no version
            import importlib.metadata
            version = importlib.metadata.version("hosm")
        ref, inputs, opts = cross_check_reference(model)
        written[model] = write_cross_check_tree(
            out_root, tool, version, model, fmu, ref, opts["start"], opts["stop"],
            opts["step"], inputs, readme=_cross_check_readme(model, tool, version, opts,
                                                             backend))
    return written


# --------------------------------------------------------------------------------------
# hosm crosscheck
# --------------------------------------------------------------------------------------

def crosscheck(out, build_dir=None, backend="python", validate=True, masters=False,
               scenarios=(), quiet=True):
    """``hosm crosscheck``: write the FMI cross-check tree of the project's FMUs of ``backend``
    and validate it with fmpy (unless ``validate`` is False); with ``masters``, run car3 and
    chain4 under every tool (:func:`compare_scenario`). With ``scenarios`` (names or scenario
    files, a user's FMU allowed), run those under every tool instead of writing the tree.
    ``--backend native``: the native FMUs, and the Ecos CLI in a clean environment (PATH
    only). Returns the exit status: 0 when every FMU passed."""
    from .. import backends
    from .compare import CROSS_MASTER_CASES, compare_scenario, cross_master_scenario, \
        format_comparison
    from .ecos import native_host_env
    paths = backends.ensure(build_dir, backend, quiet=quiet)
    fmus = Path(next(iter(paths.values()))).parent  # the backend's FMUs
    base_dir = fmus.parent if backend == "native" else fmus
    cli_env = native_host_env() if backend == "native" else None
    out = Path(out)
    ok = True
    if not scenarios:
        written = write_cross_check(out, base_dir, backend)
        if not validate:
            for model, folder in written.items():
                print(f"{model:<16} {folder}")
        else:
            report = {Path(e["path"]).resolve(): e for e in run_cross_check(out).values()}
            for model, folder in written.items():
                entry = report[Path(folder).resolve()]
                ok &= entry["passed"]
                print(f"{model:<16} {'passed' if entry['passed'] else 'FAILED'}  {folder}")
                for message in entry["messages"]:
                    print(f"    {message}")
    if masters or scenarios:
        print(f"{backend} FMUs: max over the run of |output(tool) - output(hosm.master)|, "
              "both Jacobi; reproduced: against the in-process loop with the tool's own time "
              "arithmetic" + (f"; the Ecos CLI with only {', '.join(sorted(cli_env))} set"
                              if cli_env else ""))
        for name in scenarios or CROSS_MASTER_CASES:
            s = cross_master_scenario(name)
            for c in compare_scenario(s, fmus, out / "masters" / backend / s.name, cli_env):
                print(format_comparison(s.name, s, c))
    return 0 if ok else 1
