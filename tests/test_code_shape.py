"""The shape the code keeps (fast tier): no import cycle among the project's modules, no private
name of one module used by another, no module over 800 lines, no function over 120 lines, and no
XML assembled from strings."""
import ast
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PACKAGES = ("hosm", "hosm_core", "fmu_src", "benchmarks")
MAX_MODULE_LINES = 800
MAX_FUNCTION_LINES = 120


def _modules():
    for pkg in PACKAGES:
        for path in sorted((REPO / pkg).rglob("*.py")):
            if "__pycache__" not in path.parts:
                yield path


def _name(path):
    rel = path.relative_to(REPO).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path, name, known):
    """Project modules imported at module level (not inside functions: a deferred import
    is how a module says it needs the other only at call time)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in tree.body:
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            subs = {f"{mod}.{a.name}" for a in node.names} & known
            out |= subs
            if len(subs) < len(node.names):  # some names are the package's own
                out.add(mod)
    return {m for m in out if m.split(".")[0] in PACKAGES}


def test_no_import_cycle():
    names = {_name(p): p for p in _modules()}
    graph = {n: {m for m in _imports(p, n, set(names)) if m in names and m != n}
             for n, p in names.items()}
    state, cycles = {}, []

    def visit(node, stack):
        state[node] = "open"
        for nxt in sorted(graph[node]):
            if state.get(nxt) == "open":
                cycles.append(stack[stack.index(nxt):] + [nxt])
            elif nxt not in state:
                visit(nxt, stack + [nxt])
        state[node] = "done"

    for n in sorted(graph):
        if n not in state:
            visit(n, [n])
    assert cycles == []


def _private(name):
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _project_module(name, known):
    """``name`` as a project module: itself, or an FMU's bundled top-level module (the files of
    ``fmu_src/`` are imported by their bare names inside an FMU)."""
    if name in known:
        return name
    return name if f"fmu_src.{name}" not in known else f"fmu_src.{name}"


def _private_uses(path, name, known):
    """Every ``from M import _x`` and ``M._x`` in ``path`` with M another project module (at
    any depth, deferred imports included)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    bound, uses = {}, []  # local name -> the project module it is bound to
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = _project_module(node.module or "", known)
            if mod not in known and mod.split(".")[0] not in PACKAGES:
                continue
            for a in node.names:
                if f"{mod}.{a.name}" in known:
                    bound[a.asname or a.name] = f"{mod}.{a.name}"
                elif _private(a.name) and mod != name:
                    uses.append(f"line {node.lineno}: from {mod} import {a.name}")
        elif isinstance(node, ast.Import):
            for a in node.names:
                mod = _project_module(a.name, known)
                if mod in known or mod.split(".")[0] in PACKAGES:
                    bound[a.asname or a.name.split(".")[0]] = mod if a.asname else \
                        mod.split(".")[0]
    for node in ast.walk(tree):
        if not (isinstance(node, ast.Attribute) and _private(node.attr)):
            continue
        chain, value = [], node.value
        while isinstance(value, ast.Attribute):
            chain.insert(0, value.attr)
            value = value.value
        if isinstance(value, ast.Name) and value.id in bound:
            mod = ".".join([bound[value.id], *chain])
            if mod in known and mod != name:
                uses.append(f"line {node.lineno}: {mod}.{node.attr}")
    return uses


def test_no_private_name_crosses_a_module():
    """A name with a leading underscore is its module's own: no other project module imports
    it or reaches it through the module (``mod._helper``). What two modules share gets a
    public name, or moves to the module both import."""
    names = {_name(p): p for p in _modules()}
    found = {n: uses for n, p in names.items() if (uses := _private_uses(p, n, set(names)))}
    assert found == {}


def test_no_test_reaches_a_private_name_of_the_product():
    """The tests too use the product's public names only (``tests/`` and ``tests/helpers``):
    what a test needs of a module is part of its interface, or is tested through it."""
    names = {_name(p): p for p in _modules()}
    tests = sorted(p for p in (REPO / "tests").rglob("*.py") if "__pycache__" not in p.parts)
    assert len(tests) > 50
    found = {str(p.relative_to(REPO)): uses for p in tests
             if (uses := _private_uses(p, _name(p), set(names)))}
    assert found == {}


def test_the_private_name_check_sees_both_forms(tmp_path):
    """The check above finds ``from M import _x`` and ``M._x``, deferred or not."""
    path = tmp_path / "probe.py"
    path.write_text("from hosm.toolchains import ssp\n"
                    "def f():\n"
                    "    from hosm.toolchains.common import _describe\n"
                    "    import hosm_core.differentiators as d\n"
                    "    return ssp._tag, d._helper, hosm_core_public\n")
    known = {"hosm.toolchains.ssp", "hosm.toolchains.common", "hosm_core.differentiators",
             "hosm.toolchains"}
    assert _private_uses(path, "hosm.probe", known) == [
        "line 3: from hosm.toolchains.common import _describe",
        "line 5: hosm.toolchains.ssp._tag", "line 5: hosm_core.differentiators._helper"]


@pytest.mark.parametrize("path", list(_modules()), ids=lambda p: str(p.relative_to(REPO)))
def test_module_and_function_sizes(path):
    text = path.read_text(encoding="utf-8")
    assert text.count("\n") <= MAX_MODULE_LINES
    long = [f"{node.name} ({node.end_lineno - node.lineno + 1} lines)"
            for node in ast.walk(ast.parse(text))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES]
    assert long == []


#: an f-string or string literal that opens an XML element with attributes
_XML_LITERAL = re.compile(r"""f?["']\s*<(?:\w+:)?\w+\s+\w+=""")


@pytest.mark.parametrize("path", list(_modules()), ids=lambda p: str(p.relative_to(REPO)))
def test_no_xml_built_from_strings(path):
    hits = [f"line {k}" for k, line in enumerate(path.read_text().splitlines(), 1)
            if _XML_LITERAL.search(line)]
    assert hits == []
