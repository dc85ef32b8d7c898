"""The variable table of each model's README, derived from its interface table.

``python -m hosm.modeldocs`` rewrites the block between the two markers below in every
``fmu_src/<Model>/README.md`` from ``fmu_src/<Model>/interface.csv``; ``--check`` only reports
the READMEs that differ (exit status 1), which is what the tests run. Output start values are
the component's outputs at the parameter defaults, as in the built FMUs.
"""
import argparse
import sys
from pathlib import Path

from hosm_core import interface
from hosm_core.components import COMPONENTS

FMU_SRC = Path(__file__).resolve().parent.parent / "fmu_src"
BEGIN = "<!-- variables: generated from interface.csv by `python -m hosm.modeldocs`; do not edit -->"
END = "<!-- end of generated variables -->"


def _cell(value):
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def _range(row):
    if row.min is None and row.max is None:
        return ""
    lo = "" if row.min is None else _cell(row.min)
    hi = "" if row.max is None else _cell(row.max)
    return f"{lo}..{hi}"


def variable_table(model):
    """The Markdown table of ``model``'s variables (name, causality, variability, type, start,
    unit, range, meaning)."""
    rows = interface.variables(model)
    outputs = COMPONENTS[model]().outputs() if model in COMPONENTS else {}
    lines = ["| name | causality | variability | type | start | unit | range | meaning |",
             "|---|---|---|---|---|---|---|---|"]
    for v in rows:
        start = outputs.get(v.name) if v.causality == "output" else v.start
        lines.append(f"| `{v.name}` | {v.causality} | {v.variability} | {v.type} | "
                     f"{_cell(start)} | {v.unit} | {_range(v)} | {v.description} |")
    return "\n".join(lines)


def models():
    return sorted(p.parent.name for p in FMU_SRC.glob("*/interface.csv"))


def render(model, text):
    """``text`` (a README) with its generated block replaced; ValueError without markers."""
    if BEGIN not in text or END not in text:
        raise ValueError(f"fmu_src/{model}/README.md: expected the markers {BEGIN!r} and "
                         f"{END!r} around the variable table")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{BEGIN}\n{variable_table(model)}\n{END}{tail}"


def stale(check_only=True):
    """The models whose README differs from its table (rewritten unless ``check_only``)."""
    out = []
    for model in models():
        path = FMU_SRC / model / "README.md"
        if not path.is_file():
            continue
        text = path.read_text(encoding="utf-8")
        new = render(model, text)
        if new != text:
            out.append(model)
            if not check_only:
                path.write_text(new, encoding="utf-8")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m hosm.modeldocs", description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true", help="report stale READMEs, change nothing")
    args = ap.parse_args(argv)
    try:
        changed = stale(check_only=args.check)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for model in changed:
        print(f"fmu_src/{model}/README.md: {'stale' if args.check else 'rewritten'}")
    return 1 if (args.check and changed) else 0


if __name__ == "__main__":
    sys.exit(main())
