"""The native FMUs' binaries for every platform of hosm.builder.platforms, tested where they run.

- Each FMU of ``hosm build`` (all platforms) has ``linux64``, ``aarch64-linux``, ``win64``
  and ``darwin64`` binaries (FMI 2.0.4 folder names), no ``.pdb`` or ``.lib``, and validates.
- linux64 and aarch64-linux: stripped ELF of the right machine, glibc 2.17 symbol versions at
  most, libc and libm only, the 34 fmi2 functions exported.
- win64: a PE32+ x86-64 DLL exporting the 34 fmi2 functions, importing KERNEL32 and the
  Universal CRT only, with no debug directory but the reproducible-build stamp.
- darwin64: one universal file with an x86_64 slice (minimum macOS 10.15) and an arm64 slice
  (minimum 11.0), read from the Mach-O load commands here; byte for byte what Debian's
  llvm-lipo-14 makes of the two slices; exports the fmi2 functions (and the two header
  symbols zig's Mach-O linker adds); links libSystem only. Built, not run: no macOS here.
- Our C master (tests/native/master.c), built by zig for each platform, runs car3 and
  chain4 over their whole horizons (parameters from the scenario files): natively for
  linux64, under qemu-aarch64-static for aarch64-linux, under wine for win64. linux64 and
  aarch64-linux equal the Python core bit for bit; win64 differs in the sigma outputs only,
  within 4 ulp of each output's magnitude over the run (the count is printed): the DLL's
  sin and cos are mingw-w64's (linked into it by zig), not glibc's; the states and the
  control are bit-equal.
- The FMI misuse cases and the bad parameters and steps of tests/test_native_equal.py give
  the same statuses and log lines on the three platforms that run.
"""
import math
import re
import struct
import subprocess
import zipfile

import numpy as np
import pytest
from fmpy.validation import validate_fmu


from helpers import cross
from helpers.native_cases import BAD_PARAMETERS, BAD_STEPS, FMI2_CS

from hosm import models  # noqa: E402
from hosm import scenario as sc  # noqa: E402
from hosm.builder import native, platforms  # noqa: E402

pytestmark = [pytest.mark.fmus, pytest.mark.tools,  # wine, qemu, llvm-lipo
              pytest.mark.xdist_group("all_platforms")]  # one worker: one build (conftest)

MODELS = models.names("native")
RUN_HERE = ("x86_64-linux", "aarch64-linux", "x86_64-windows")
FOLDERS = {"linux64": ".so", "aarch64-linux": ".so", "win64": ".dll", "darwin64": ".dylib"}


def _entry(fmu_dir, model, folder):
    with zipfile.ZipFile(fmu_dir / f"{model}.fmu") as z:
        return z.read(f"binaries/{folder}/{model}{FOLDERS[folder]}")


def _file(tmp_path, fmu_dir, model, folder):
    path = tmp_path / folder / f"{model}{FOLDERS[folder]}"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(_entry(fmu_dir, model, folder))
    return path


def _tool(*cmd):
    return subprocess.run(list(map(str, cmd)), capture_output=True, text=True,
                          check=True).stdout


@pytest.mark.parametrize("model", MODELS)
def test_folders_and_validation(model, all_platforms_dir):
    path = all_platforms_dir / f"{model}.fmu"
    with zipfile.ZipFile(path) as z:
        binaries = sorted(n for n in z.namelist() if n.startswith("binaries/"))
    assert binaries == sorted(f"binaries/{f}/{model}{s}" for f, s in FOLDERS.items())
    assert validate_fmu(str(path)) == []
    assert native.platforms_in(path, model) == set(platforms.PLATFORMS)


def test_reproducible_and_host_binary_is_the_same(all_platforms_dir, fmu_dir, tmp_path):
    """A second build for all platforms (afresh: ``force``, not from the FMU cache) is
    byte-identical; the quick build's (--platforms host) binary is the all-platform build's,
    and the GUID is the same."""
    again = native.build(tmp_path / "again", names=["HosmController"], quiet=True, force=True)
    assert again["HosmController"].read_bytes() == \
        (all_platforms_dir / "HosmController.fmu").read_bytes()
    host = platforms.host()
    assert _entry(fmu_dir / "native", "HosmController", host.fmi2_folder) == \
        _entry(all_platforms_dir, "HosmController", host.fmi2_folder)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("folder,machine", [("linux64", "X86-64"), ("aarch64-linux", "AArch64")])
def test_linux_binaries(model, folder, machine, all_platforms_dir, tmp_path):
    so = _file(tmp_path, all_platforms_dir, model, folder)
    header = _tool("readelf", "-h", so)
    assert re.search(rf"Machine:\s+.*{machine}$", header, re.M), header
    sections = _tool("readelf", "-S", "-W", so)
    assert ".debug" not in sections and ".symtab" not in sections  # stripped
    versions = set(re.findall(r"GLIBC_([0-9.]+)", _tool("readelf", "-V", "-W", so)))
    assert max(tuple(map(int, v.split("."))) for v in versions) <= (2, 17), versions
    needed = set(re.findall(r"\(NEEDED\).*\[(.+)\]", _tool("readelf", "-d", so)))
    assert "libc.so.6" in needed and needed <= {"libc.so.6", "libm.so.6"}, needed
    dyn = _tool("nm", "-D", "--defined-only", so)
    assert {line.split()[-1] for line in dyn.splitlines() if line.strip()} == FMI2_CS


@pytest.mark.parametrize("model", MODELS)
def test_windows_dll(model, all_platforms_dir, tmp_path):
    objdump = cross.require_tool("llvm-objdump-14", "llvm-14")
    dll = _file(tmp_path, all_platforms_dir, model, "win64")
    info = _tool(objdump, "-p", dll)
    assert dll.read_bytes()[:2] == b"MZ" and "file format coff-x86-64" in _tool(objdump, "-f", dll)
    exports = info.split("Export Table:")[1]
    assert set(re.findall(r"^\s+\d+\s+0x[0-9a-f]+\s+(\w+)$", exports, re.M)) == FMI2_CS
    imports = set(re.findall(r"DLL Name: (\S+)", info))
    assert all(i == "KERNEL32.dll" or i.startswith("api-ms-win-crt-") for i in imports), imports
    debug = _tool(cross.require_tool("llvm-readobj-14", "llvm-14"), "--coff-debug-directory",
                  dll)
    assert set(re.findall(r"Type: (\w+)", debug)) <= {"Repro"}, debug  # no CodeView: no .pdb


def _macho_slices(data):
    """(cputype, minos, exported names) per slice, from the fat header and the load
    commands (LC_BUILD_VERSION = 0x32)."""
    magic, n = struct.unpack_from(">II", data)
    assert magic == 0xCAFEBABE
    out = {}
    for i in range(n):
        cputype, _, offset, size, _ = struct.unpack_from(">IIIII", data, 8 + 20 * i)
        thin = data[offset:offset + size]
        _, _, _, filetype, ncmds, _, _, _ = struct.unpack_from("<IiiIIIII", thin)
        assert filetype == 6  # MH_DYLIB
        at, minos = 32, None
        for _ in range(ncmds):
            cmd, cmdsize = struct.unpack_from("<II", thin, at)
            if cmd == 0x32:
                platform, version = struct.unpack_from("<II", thin, at + 8)
                assert platform == 1  # macOS
                minos = (version >> 16, (version >> 8) & 0xFF)
            at += cmdsize
        out[cputype] = minos
    return out


@pytest.mark.parametrize("model", MODELS)
def test_macos_universal_binary(model, all_platforms_dir, tmp_path):
    """Both slices, their minimum macOS, what llvm-lipo makes of them, exports, libraries.
    The macOS binaries are built and inspected, not run (no macOS here)."""
    lipo = cross.require_tool("llvm-lipo-14", "llvm-14")
    fat = _file(tmp_path, all_platforms_dir, model, "darwin64")
    data = fat.read_bytes()
    assert _macho_slices(data) == {0x01000007: (10, 15), 0x0100000C: (11, 0)}
    assert _tool(lipo, "-archs", fat).split() == ["x86_64", "arm64"]
    thin = {}
    for arch in ("x86_64", "arm64"):
        thin[arch] = tmp_path / f"{arch}.dylib"
        _tool(lipo, fat, "-thin", arch, "-output", thin[arch])
        objdump = cross.require_tool("llvm-objdump-14", "llvm-14")
        exports = _tool(objdump, "--macho", "--exports-trie", thin[arch])
        names = set(re.findall(r"^0x[0-9A-F]+\s+_(\w+)$", exports, re.M))
        # zig's Mach-O linker also exports the image's own header symbols
        assert names == FMI2_CS | {"_mh_dylib_header", "__dso_handle"}, names
        libs = re.findall(r"cmd LC_LOAD_DYLIB\s+cmdsize \d+\s+name (\S+)",
                          _tool(objdump, "--macho", "--private-headers", thin[arch]))
        assert libs == ["/usr/lib/libSystem.B.dylib"], libs
    again = tmp_path / "lipo.dylib"
    _tool(lipo, "-create", thin["x86_64"], thin["arm64"], "-output", again)
    assert again.read_bytes() == data  # our universal() writes what lipo writes


# --- running them -----------------------------------------------------------------------

@pytest.fixture(scope="module")
def masters(tmp_path_factory, all_platforms_dir):
    """platform key -> (master executable, model -> (binary, GUID)), for the platforms
    that run here; a missing runner fails the test that needs it."""
    root = tmp_path_factory.mktemp("masters")
    return {key: (cross.build_master(key, root),
                  cross.extract_binaries(all_platforms_dir, key, root / key))
            for key in RUN_HERE}


def _scenario_rows(key, masters, name, tmp_path):
    cross.require(key)
    s = sc.load(name)
    exe, binaries = masters[key]
    script = cross.scenario_script(key, binaries, s).write(tmp_path / f"{name}.txt")
    return s, cross.rows(cross.run_master(key, exe, script), len(s.record))


def _reference(s):
    ref = sc.run_in_process(s)
    return np.column_stack([ref[f"{i}.{v}"] for i, v in s.record])


@pytest.mark.importer(lambda p: "qemu" if p["key"] == "aarch64-linux" else "c-host",
                       backend="native", platform=lambda p: p["key"],
                       what="the C master of the platform (under qemu-aarch64 for "
                            "aarch64-linux): every recorded value bit-equal to the core")
@pytest.mark.parametrize("name", ["car3", "chain4"])
@pytest.mark.parametrize("key", ["x86_64-linux", "aarch64-linux"])
def test_linux_platforms_bit_equal_to_the_core(key, name, masters, tmp_path):
    """linux64 natively and aarch64-linux under qemu: every recorded value of the whole
    horizon (car3: 30 s at tau = 1e-3; chain4: 12 s at 1e-2) equal to the Python core's."""
    s, got = _scenario_rows(key, masters, name, tmp_path)
    ref = _reference(s)
    diff = int((cross.ulp_distance(got, ref) > 0).sum())
    print(f"\n{key} {name}: {got.size - diff} of {got.size} values bit-equal to hosm_core")
    assert got.shape == ref.shape and diff == 0


def _wine_libm(masters, tmp_path, calls):
    """The win64 C library's results (as the DLLs link it) for (function, args) calls."""
    exe, _ = masters["x86_64-windows"]
    script = tmp_path / "libm.txt"
    script.write_text("".join(f"{fn} {' '.join(cross.bits(a) for a in args)}\n"
                              for fn, args in calls))
    out = cross.run_master("x86_64-windows", exe, script)
    return [cross.from_bits(line.split()[1]) for line in out]


@pytest.mark.importer("wine", backend="native", platform="x86_64-windows",
                       what="the C master built for win64 under wine: states and control "
                            "bit-equal to the core, sigma within 4 ulp (wine's sin)")
@pytest.mark.parametrize("name", ["car3", "chain4"])
def test_win64_within_4_ulp_and_why(name, masters, tmp_path):
    """win64 under wine: the states and the control bit-equal to the Python core, the sigma
    outputs within 4 ulp of each output's largest magnitude over the run (counts printed).
    The cause: the DLLs import only pow from the Universal CRT; sin and cos are mingw-w64's,
    linked in. For chain4 the rows whose outputs differ are rows where that sin differs from
    glibc's at one of the model's arguments, the first such row among them."""
    s, got = _scenario_rows("x86_64-windows", masters, name, tmp_path)
    ref = _reference(s)
    ulps = cross.ulp_distance(got, ref)
    differing = int((ulps > 0).sum())
    print(f"\nx86_64-windows {name}: {differing} of {got.size} values differ from hosm_core")
    for j, (inst, var) in enumerate(s.record):
        scale = np.spacing(np.abs(ref[:, j]).max())
        worst = float(np.abs(got[:, j] - ref[:, j]).max() / scale)
        print(f"  {inst}.{var}: {int((ulps[:, j] > 0).sum())} differ, at most {worst:.2f} "
              f"ulp of its magnitude ({int(ulps[:, j].max())} ulp of the value itself)")
        if var.startswith("sigma"):
            assert worst <= 4.0
        else:
            assert (ulps[:, j] == 0).all(), (inst, var)
    assert differing > 0  # if this changes, so does the README's account
    if name == "chain4":
        # the reference z^(j)(t_k) = 2 sin(t + j pi/2) - sqrt2^(j+1) sin(sqrt2 t + j pi/2)
        # the plant's time after the step from k tau: k tau + tau (row 0: 0)
        t = [0.0] + [k * s.tau + s.tau for k in range(got.shape[0] - 1)]
        s2 = math.sqrt(2.0)
        args = [(k, a) for k in range(len(t)) for j in range(4)
                for a in (t[k] + j * math.pi / 2.0, s2 * t[k] + j * math.pi / 2.0)]
        wine_sin = _wine_libm(masters, tmp_path, [("sin", (a,)) for _, a in args])
        sin_rows = {k for (k, a), w in zip(args, wine_sin) if w != math.sin(a)}
        pows = _wine_libm(masters, tmp_path, [("pow", (s2, j + 1.0)) for j in range(4)])
        assert pows == [s2 ** (j + 1) for j in range(4)]  # pow is not the cause here
        out_rows = set(np.nonzero((ulps > 0).any(axis=1))[0].tolist())
        print(f"  sin differs from glibc's at {len(sin_rows)} of {len(t)} rows; the outputs "
              f"differ at {len(out_rows)} rows, all among them")
        assert out_rows <= sin_rows and min(out_rows) == min(sin_rows)


def _runs(model, params):
    """Whether the Python core accepts ``params`` and starts with finite outputs (a
    subnormal gain, entries beyond n): such a case logs nothing on any platform."""
    import math
    from hosm_core.errors import HosmError
    if not isinstance(params, dict):
        return False
    try:
        outputs = models.component(model)(**params).outputs()
    except (HosmError, ArithmeticError):  # a rejected value; an overflow at the start
        return False
    return all(math.isfinite(v) for v in outputs.values())


def _cases():
    cases = [(model, params, []) for model, params in BAD_PARAMETERS]
    cases += [(model, params, [a for k, x in enumerate(inputs)
                               for a in [*(("set", n, v) for n, v in x.items()),
                                         ("step", k * tau, tau)]])
              for model, params, tau, inputs in BAD_STEPS]
    h = "HosmController"
    cases += [(h, {}, acts) for acts in (
        [("setr", "u", 5.0)], [("setr", 99999, 1.0)], [("getr", 99999)],
        [("seti", "alpha", 3)], [("setr", "r", 2.5)], [("step", 0.0, 0.0)],
        [("step", 0.0, math.nan)], [("step", math.nan, 1e-3)],
        [("step", 0.0, 1e-3), ("step", -5.0, 1e-3)], [("step", 0.0, 1e-3), ("step", 2e-3, 1e-3)],
        [("step", 0.0, 1e-3), ("terminate",), ("step", 1e-3, 1e-3)],
        [("seti", "r", 4)], [("enter",)])]
    cases.append((h, "00000000-0000-0000-0000-000000000000", []))  # a wrong GUID
    return cases


def test_misuse_and_bad_parameters_alike_on_every_platform(masters, tmp_path):
    """Every case prints the same statuses and log lines on linux64, aarch64-linux and
    win64: the checks, the messages (Python's repr of the values) and the recovery after
    fmi2Reset do not depend on the platform."""
    cases = _cases()
    outputs = {}
    for key in RUN_HERE:
        cross.require(key)
        exe, binaries = masters[key]
        script = cross.misuse_script(key, binaries, cases).write(tmp_path / f"misuse-{key}.txt")
        outputs[key] = cross.cases_by_line(cross.run_master(key, exe, script))
    base = outputs["x86_64-linux"]
    assert len(base) == len(cases)
    errors = [sum(1 for line in case if line.startswith("log c Error")) for case in base]
    allowed = [_runs(m, p) and not acts for m, p, acts in cases]  # what the core accepts
    assert [n == 0 for n in errors] == allowed, [c for c, n in zip(cases, errors) if not n]
    for key in RUN_HERE[1:]:
        differ = [(cases[i], a, b) for i, (a, b) in enumerate(zip(base, outputs[key])) if a != b]
        assert not differ, (key, differ[:2])
    print(f"\n{len(cases)} cases, {sum(map(len, base))} lines, {sum(errors)} logged errors: the "
          f"same on {', '.join(RUN_HERE)}")
