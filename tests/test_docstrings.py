"""Every public function of the API reference is documented (fast tier), in the manner of
python-control's docstring test: a public function, class or method of the modules of the API
reference (``tools/build_docs.py``'s ``API_MODULES``: every module of ``hosm_core`` and the
public parts of ``hosm``) has a docstring, and every parameter of its signature is listed in
its numpydoc ``Parameters`` (or ``Other Parameters``) section; a class's constructor
parameters are documented in the class docstring (``Parameters``, or ``Attributes`` for a
dataclass's fields) or in ``__init__``'s.

Public: a name without a leading underscore, defined in that module (not imported), and for
methods defined in that class.
"""
import importlib
import inspect
import runpy
from pathlib import Path

import pytest
from numpydoc.docscrape import ClassDoc, FunctionDoc

REPO = Path(__file__).resolve().parent.parent
API_MODULES = runpy.run_path(str(REPO / "tools" / "build_docs.py"))["API_MODULES"]

def _public(module):
    """(qualified name, object, owner class or None) of the public callables of ``module``."""
    for name, obj in vars(module).items():
        if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
            continue
        if inspect.isfunction(obj):
            yield f"{module.__name__}.{name}", obj, None
        elif inspect.isclass(obj):
            yield f"{module.__name__}.{name}", obj, None
            for attr, member in vars(obj).items():
                if attr.startswith("_"):
                    continue
                if isinstance(member, (staticmethod, classmethod)):
                    member = member.__func__
                if inspect.isfunction(member):
                    yield f"{module.__name__}.{name}.{attr}", member, obj


def _documented(doc, sections=("Parameters", "Other Parameters")):
    names = set()
    for section in sections:
        for p in doc[section]:
            for part in p.name.split(","):
                names.add(part.strip().lstrip("*"))
    return names


def _signature_params(obj):
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return []
    return [n for n, p in sig.parameters.items() if n not in ("self", "cls")]


def check(qualname, obj, owner):
    """The problems of one public callable: '' when it is documented."""
    if inspect.isclass(obj):
        if not inspect.getdoc(obj):
            return f"{qualname}: no docstring"
        init = vars(obj).get("__init__")
        params = _signature_params(init) if inspect.isfunction(init) else []
        if not params:
            return ""
        # a dataclass's fields are its constructor's parameters: Attributes document them too
        have = _documented(ClassDoc(obj, config={"show_class_members": False}),
                           ("Parameters", "Other Parameters", "Attributes"))
        if inspect.isfunction(init) and init.__doc__:
            have |= _documented(FunctionDoc(init))
        missing = [p for p in params if p not in have]
        return f"{qualname}: parameters not documented: {missing}" if missing else ""
    if not obj.__doc__ or not obj.__doc__.strip():
        return f"{qualname}: no docstring"
    params = _signature_params(obj)
    if not params:
        return ""
    missing = [p for p in params if p not in _documented(FunctionDoc(obj))]
    return f"{qualname}: parameters not documented: {missing}" if missing else ""


def _all_problems():
    out = {}
    for name in API_MODULES:
        for qualname, obj, owner in _public(importlib.import_module(name)):
            problem = check(qualname, obj, owner)
            if problem:
                out[qualname] = problem
    return out


PROBLEMS = _all_problems()


def test_every_public_function_has_a_docstring():
    assert sorted(p for p in PROBLEMS.values() if p.endswith("no docstring")) == []


def test_every_parameter_is_documented():
    assert sorted(p for p in PROBLEMS.values() if "not documented" in p) == []


def test_the_check_itself():
    def documented(a, b=1):
        """Something.

        Parameters
        ----------
        a, b : int
            Two numbers.
        """

    def half(a, b):
        """Something about ``a`` and ``b`` in prose only."""

    def bare(a):
        pass

    assert check("documented", documented, None) == ""
    assert check("half", half, None) == "half: parameters not documented: ['a', 'b']"
    assert check("bare", bare, None) == "bare: no docstring"


@pytest.mark.parametrize("module", ["hosm_core.laws", "hosm.master", "hosm.builder"])
def test_the_reference_covers_the_modules_users_script_against(module):
    assert module in API_MODULES
