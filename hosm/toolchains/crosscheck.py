"""FMI cross-check trees: one FMU laid out as the FMI cross-check repository expects, and the
checks of ``fmpy.cross_check`` run on such a tree (:func:`run_cross_check`)."""
import shutil
import warnings
from pathlib import Path

import numpy as np

from .masters import ExternalMasterError

__all__ = ["write_cross_check_tree", "run_cross_check"]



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
