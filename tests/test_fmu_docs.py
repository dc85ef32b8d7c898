"""Each FMU documents itself: ``documentation/index.html`` (FMI 2.0 section 2.3), rendered
from the model's README by :mod:`hosm.builder.fmu_docs`, in both backends; the page is part of
the GUID digest; the FMUs still validate."""
import html
import zipfile

import pytest

from hosm import models
from hosm.builder import fmu_docs, native, pythonfmu

MODELS = models.names()


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("backend", ["python", "native"])
def test_the_page_holds_the_variables_the_version_and_the_host(model, backend):
    page = fmu_docs.page(model, backend).decode("utf-8")
    assert page.startswith("<!DOCTYPE html>")
    for v in models.variables(model):
        assert f"<code>{html.escape(v.name)}</code>" in page, v.name
    assert "<table>" in page
    assert f"hosm {fmu_docs.project_version()}" in page
    assert html.escape(fmu_docs.HOST[backend]) in page
    assert "<script" not in page and "http" not in page.split("<main>")[0]


@pytest.mark.parametrize("guid", [pythonfmu.guid, native.guid], ids=["python", "native"])
def test_the_page_decides_the_guid(guid, monkeypatch):
    before = guid("HosmController")
    real = fmu_docs.page
    monkeypatch.setattr(fmu_docs, "page", lambda m, b: real(m, b) + b"<!-- edited -->")
    assert guid("HosmController") != before


@pytest.mark.fmus
@pytest.mark.parametrize("backend", ["python", "native"])
def test_every_built_fmu_carries_its_page_and_validates(fmu_dir, backend):
    from fmpy.validation import validate_fmu
    folder = fmu_dir / "native" if backend == "native" else fmu_dir
    for model in models.names(backend):
        path = folder / f"{model}.fmu"
        with zipfile.ZipFile(path) as z:
            assert z.read(fmu_docs.INDEX) == fmu_docs.page(model, backend)
        assert validate_fmu(str(path)) == []
