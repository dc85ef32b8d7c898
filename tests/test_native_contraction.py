"""The native FMUs' sources switch floating-point contraction off themselves, so a build on a
CPU with fused multiply-add and no flags (fmpy compile's CMake in GNU mode, -march with FMA)
gives the same doubles: compiled with gcc -O2 -mfma and no -std or -ffp-contract flag, the
assembly of every model's sources/all.c holds no fused multiply-add instruction, where the
same compiler fuses a * b + c in a file without the project's header."""
import re
import subprocess
import zipfile

import pytest

from hosm import models

pytestmark = [pytest.mark.fmus, pytest.mark.tools]  # gcc

FMA = re.compile(r"\bvf(n)?m(add|sub)\d+[sp]d\b")


def _asm(source_dir, c_file, tmp_path):
    out = tmp_path / (c_file.stem + ".s")
    subprocess.run(["gcc", "-O2", "-mfma", "-S", "-I", str(source_dir), "-o", str(out),
                    str(c_file)], check=True, capture_output=True, text=True)
    return out.read_text()


def test_this_gcc_fuses_without_the_header(tmp_path):
    c = tmp_path / "plain.c"
    c.write_text("double f(double a, double b, double c) { return a * b + c; }\n")
    assert FMA.search(_asm(tmp_path, c, tmp_path))


@pytest.mark.parametrize("model", models.names("native"))
def test_no_fused_multiply_add_in_the_native_sources(model, fmu_dir, tmp_path):
    src = tmp_path / model
    with zipfile.ZipFile(fmu_dir / "native" / f"{model}.fmu") as z:
        for name in z.namelist():
            if name.startswith("sources/"):
                z.extract(name, src)
    asm = _asm(src / "sources", src / "sources" / "all.c", tmp_path)
    assert "fmi2DoStep" in asm
    assert not FMA.search(asm), FMA.search(asm).group(0)
