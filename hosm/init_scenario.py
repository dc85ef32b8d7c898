"""``hosm init-scenario PLANT.fmu``: a starting scenario for a user's plant FMU.

The scenario couples ``HosmController`` (instance ``controller``, stepped first) to the user's
FMU (instance ``plant``, named by its file): the plant output the user names as sigma goes to
``controller.sigma``, ``controller.u`` goes to the plant input the user names, and, when the
plant outputs the derivatives sigma', ..., sigma^(r-1), those go to ``controller.sigma_d1..``
with ``derivative_source = 1``; otherwise the controller's own arbitrary-order differentiator
(order r - 1) estimates them from sigma alone. alpha and the differentiator's L come from the
tuning rule, :func:`hosm.tuning.suggest`, on the bounds the user passes (sigma^(r) =
h + g u, ``|h| <= C``, ``0 < K_m <= g <= K_M``), which the file keeps in its ``[tuning]``
table: with ``differentiator_gain = "rule"`` the loader computes L from alpha, so that
``--set controller.alpha=...`` and a sweep over alpha take the rule's L at each alpha. With
``--input-gain G`` (a nominal ``g_n`` of g, docs/design/known-input.md) the controller feeds
``g_n u`` into its differentiator (its ``input_gain`` parameter), the ``[tuning]`` table keeps
``input_gain = G`` and L bounds only the unknown part, ``|h| + max |g - g_n| alpha`` (the rule
of ``hosm tune --input-gain``); the differentiator is then the implicit one (discretization
2), the scheme whose margin the rule quotes. Every name is checked against the FMU's
modelDescription by the scenario loader before the file is written.
"""
import json
import math
import os
from pathlib import Path

from hosm_core.errors import ScenarioError

from .scenario import DEFAULT_CONVERGED_BELOW, RULE


def _toml(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else "nan"
    if isinstance(value, str):
        return json.dumps(value)      # a TOML basic string
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"no TOML for {value!r}")


def controller_parameters(rec, derivatives):
    """HosmController's parameters for the rule's suggestion: measured derivatives
    (``derivative_source = 1``) or the arbitrary-order differentiator of order r - 1 with
    ``differentiator_gain = "rule"`` (``differentiator = 1``: L follows alpha by the tuning
    rule on the scenario's ``[tuning]`` bounds), the nested law; with the rule's
    ``input_gain`` g_n > 0 the controller's ``input_gain = g_n`` and the implicit
    discretization (2), else Euler (0).

    Parameters
    ----------
    rec : dict
        :func:`hosm.tuning.suggest`'s result.
    derivatives : sequence of str
        The plant's derivative outputs (empty: estimated from sigma).
    """
    p = dict(r=rec["r"], law=0, alpha=float(rec["alpha"]))
    if derivatives:
        p["derivative_source"] = 1
    else:   # L follows alpha by the rule on the [tuning] bounds (hosm.scenario.RULE)
        gn = rec.get("input_gain", 0.0)
        p.update(derivative_source=0, differentiator=1, differentiator_order=rec["order"],
                 differentiator_gain=RULE, discretization=2 if gn else 0)
        if gn:
            p["input_gain"] = float(gn)
    return p


def scenario_text(fmu, out, sigma, u, r, C, Km, KM, derivatives=(), metrics=(), alpha=None,
                  tau=1e-3, stop=10.0, window=None, name=None, input_gain=0.0):
    """The TOML text of the starting scenario (see the module docstring) and the rule's
    suggestion (a dict of :func:`hosm.tuning.suggest`).

    Parameters
    ----------
    fmu : str or Path
        The plant's .fmu file.
    out : str or Path
        The scenario file to be (the FMU's path is written relative to its folder).
    sigma : str
        The plant output that is sigma.
    u : str
        The plant input driven by ``controller.u``.
    r : int
        Relative degree.
    C, Km, KM : float
        The bounds of sigma^(r) = h + g u: ``|h| <= C``, ``Km <= g <= KM``.
    derivatives : sequence of str
        Plant outputs sigma', ..., sigma^(r-1), if it has them.
    metrics : sequence of str
        Plant outputs of the table (default: ``sigma`` and ``derivatives``).
    alpha : float, optional
        alpha if already chosen.
    tau, stop : float
        Communication step and horizon [s].
    window : (float, float), optional
        The window of the sups (default: the second half of the horizon).
    name : str, optional
        The scenario's name (default: the file's stem).
    input_gain : float
        ``g_n >= 0`` (0: none): the nominal g the controller feeds with its applied control
        into its differentiator (not with ``derivatives``: they replace the differentiator).
    """
    from . import userfmu
    from .tuning import suggest
    fmu = Path(fmu).resolve()
    md = userfmu.describe(fmu, f"init-scenario {fmu}: ")
    derivatives = list(derivatives or ())
    rec = suggest(r, C, Km, KM, alpha=alpha, input_gain=input_gain)
    if derivatives and rec["input_gain"]:
        raise ScenarioError(f"--input-gain {rec['input_gain']:g} with --derivatives: expected "
                            "one of them (the input gain feeds the controller's "
                            "differentiator, which measured derivatives replace)")
    if derivatives and len(derivatives) != rec["r"] - 1:
        raise ScenarioError(f"--derivatives {','.join(derivatives)}: expected r - 1 = "
                            f"{rec['r'] - 1} plant outputs (sigma', ..., sigma^(r-1)), got "
                            f"{len(derivatives)}")
    metrics = list(metrics or ()) or [sigma] + derivatives
    window = list(window) if window else [stop / 2, stop]
    rel = os.path.relpath(fmu, Path(out).resolve().parent)
    conns = [[f"plant.{sigma}", "controller.sigma"], ["controller.u", f"plant.{u}"]]
    conns += [[f"plant.{d}", f"controller.sigma_d{j}"] for j, d in enumerate(derivatives, 1)]
    plant = userfmu.parameters(fmu)
    gn = rec["input_gain"]
    rule = ([f"# L_rule = C + max(K_M - g_n, g_n - K_m) alpha = {rec['L_rule']:.4g}: it bounds "
             "only the unknown part", "# h + (g - g_n) u of sigma^(r)."] if gn else
            [f"# L_rule = C + K_M alpha = {rec['L_rule']:.4g}."])
    lip = (f"(C + max(K_M - g_n, g_n - K_m) alpha), fed g_n u with g_n = {gn:g} "
           "(input_gain), implicit" if gn else "(C + K_M alpha)")
    how = (f"the plant's derivatives {', '.join(derivatives)} measured (derivative_source = 1)"
           if derivatives else f"sigma alone fed back, the controller's differentiator of order "
                               f"{rec['order']} with L = {rec['margin']:g} {lip}")
    command = (f"hosm tune --r {rec['r']} --C {C:g} --Km {Km:g} --KM {KM:g}"
               + (f" --input-gain {gn:g}" if gn else ""))
    description = (f"HosmController on {md.modelName}: sigma = plant.{sigma}, u -> plant.{u}, "
                   + how)
    lines = [
        f"# Written by `hosm init-scenario` for {md.modelName} ({fmu.name}).",
        f"# The tuning rule ({command}): alpha = {rec['alpha']:.4g},",
        *rule,
        "# Run it: hosm run THIS.toml; sweep it: hosm sweep THIS.toml --grid tau=1e-3,5e-4 ...",
        f"name = {_toml(name or Path(out).stem)}",
        f"description = {_toml(description)}",
        f"tau = {_toml(float(tau))}",
        f"stop = {_toml(float(stop))}",
        f"window = {_toml([float(w) for w in window])}",
        'ordering = "gauss-seidel"',
        'order = ["controller", "plant"]     # the controller first: no extra delay',
        f"metrics = {_toml([f'plant.{m}' for m in metrics])}",
        f"# converged_below = {DEFAULT_CONVERGED_BELOW:g}    # hosm run's verdict: abs(sigma) "
        "below this band (sigma's units) from the window's start on",
        "connections = [",
        *[f"    {_toml(c)}," for c in conns],
        "]",
        "",
        "[components.controller]",
        'model = "HosmController"',
        f"parameters = {_toml(controller_parameters(rec, derivatives))}",
        "",
        "[components.plant]",
        f"fmu = {_toml(Path(rel).as_posix())}     # relative to this file",
        f"parameters = {_toml(plant)}     # the FMU's start values",
        "",
        "# The plant's bounds, sigma^(r) = h + g u with |h| <= C, Km <= g <= KM (hosm tune):",
        *(['# with differentiator_gain = "rule" and input_gain = g_n, L = margin',
            "# (C + max(KM - g_n, g_n - Km) |alpha|) at every alpha; --set "
            "controller.input_gain changes",
            "# what the controller feeds, not this g_n nor L."]
          if gn else ['# with differentiator_gain = "rule", L = margin (C + KM |alpha|) at '
                      'every alpha.']),
        "[tuning]",
        f"C = {_toml(float(C))}",
        f"Km = {_toml(float(Km))}",
        f"KM = {_toml(float(KM))}",
        f"margin = {_toml(float(rec['margin']))}",
        *([f"input_gain = {_toml(float(gn))}"] if gn else []),
        "",
    ]
    return "\n".join(lines), rec


def write(fmu, sigma, u, r, C, Km, KM, derivatives=(), metrics=(), alpha=None, tau=1e-3,
          stop=10.0, window=None, out=None, name=None, force=False, input_gain=0.0):
    """Write the starting scenario after loading it once (every name checked against the
    FMU); return (path, the rule's suggestion).

    Parameters
    ----------
    fmu, sigma, u, r, C, Km, KM, derivatives, metrics, alpha, tau, stop, window, name, input_gain
        As for :func:`scenario_text`.
    out : str or Path, optional
        The scenario file (default: the FMU's path with ``.toml``).
    force : bool
        Replace an existing ``out``.
    """
    from . import scenario as sc
    from . import userfmu
    userfmu.resolve(str(fmu), ".", "init-scenario: ", relative="the current folder")
    fmu = Path(fmu)
    out = Path(out) if out else fmu.with_suffix(".toml")
    if out.suffix != ".toml":
        raise ScenarioError(f"--out {out}: expected a .toml file name")
    if out.exists() and not force:
        raise ScenarioError(f"{out} exists: expected a new file (or --force to replace it)")
    text, rec = scenario_text(fmu, out, sigma, u, r, C, Km, KM, derivatives, metrics, alpha,
                              tau, stop, window, name, input_gain)
    sc.loads(text, str(out), base_dir=out.resolve().parent)   # every name, before writing
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    return out, rec
