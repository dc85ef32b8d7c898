"""What each model folder holds that is generated: the variable table of its README and its
reference result.

``python -m hosm.modeldocs`` rewrites, in every model folder (:mod:`hosm.models`), the block
between the two markers below in ``README.md`` from ``interface.csv``, and
``<Model>_ref.csv``, the reference result of the model's cross-check experiment computed in
process (:func:`hosm.toolchains.crosscheck.cross_check_reference`); ``--check`` only reports the
files that differ (exit status 1), which is what the tests run. Output start values are the
component's outputs at the parameter defaults, as in the built FMUs.
"""
import argparse
import sys

from hosm_core.interface import expected

from . import models as _models

BEGIN = "<!-- variables: generated from interface.csv by `python -m hosm.modeldocs`; do not edit -->"
END = "<!-- end of generated variables -->"


def _cell(value):
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def _allowed(row):
    """What a parameter or input allows, in the words of its check's message (outputs:
    nothing)."""
    return "" if row.causality == "output" else expected(row)


#: the columns of :func:`variable_table` (the documentation site lays the last one out under
#: each variable: docs/_ext/hosm_docs.py)
HEADER = ("name", "causality", "variability", "type", "start", "unit", "allowed", "meaning")


def variable_table(model):
    """The Markdown table of ``model``'s variables (name, causality, variability, type, start,
    unit, what a value must be, meaning)."""
    rows = _models.variables(model)
    outputs = _models.component(model)().outputs()
    lines = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
    for v in rows:
        start = outputs.get(v.name) if v.causality == "output" else v.start
        lines.append(f"| `{v.name}` | {v.causality} | {v.variability} | {v.type} | "
                     f"{_cell(start)} | {v.unit} | {_allowed(v)} | {v.description} |")
    return "\n".join(lines)


def models():
    return _models.names()


def reference_text(model):
    """``<model>_ref.csv``: time and the cross-check outputs at every communication point,
    each value as its shortest round-trip decimal (so the file holds the doubles exactly)."""
    from .toolchains.crosscheck import cross_check_reference
    ref, _, _ = cross_check_reference(model)
    names = list(ref)
    lines = [",".join(names)]
    lines += [",".join(repr(float(ref[n][k])) for n in names) for k in range(len(ref["time"]))]
    return "\n".join(lines) + "\n"


def render(model, text):
    """``text`` (a README) with its generated block replaced; ValueError without markers."""
    if BEGIN not in text or END not in text:
        raise ValueError(f"fmu_src/{model}/README.md: expected the markers {BEGIN!r} and "
                         f"{END!r} around the variable table")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{BEGIN}\n{variable_table(model)}\n{END}{tail}"


def generated(model):
    """path -> the text it should hold, for the generated files of ``model``'s folder."""
    m = _models.get(model)
    out = {m.readme: render(model, m.readme.read_text(encoding="utf-8"))}
    if m.crosscheck is not None:
        out[m.reference] = reference_text(model)
    return out


def stale(check_only=True):
    """The generated files that differ from what their model folder gives (rewritten unless
    ``check_only``), as paths relative to ``fmu_src``."""
    out = []
    for model in models():
        for path, new in generated(model).items():
            old = path.read_text(encoding="utf-8") if path.is_file() else None
            if new != old:
                out.append(path.relative_to(_models.root()).as_posix())
                if not check_only:
                    path.write_text(new, encoding="utf-8")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m hosm.modeldocs", description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true",
                    help="report stale generated files, change nothing")
    args = ap.parse_args(argv)
    try:
        changed = stale(check_only=args.check)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for path in changed:
        print(f"fmu_src/{path}: {'stale' if args.check else 'rewritten'}")
    return 1 if (args.check and changed) else 0


if __name__ == "__main__":
    sys.exit(main())
