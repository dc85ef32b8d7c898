"""The platforms a native FMU carries a binary for, and the one compiler that makes them all.

:data:`PLATFORMS` is the one table: platform key (the FMI 3.0 platform tuple) -> its zig
target (architecture, OS and the oldest OS release it runs on), the binaries folder of FMI 2.0
(2.0.4 names) and of FMI 3.0, and the binary's suffix. :func:`compile_binary` compiles a
source-code FMU's ``sources/all.c`` for one platform and knows nothing of the FMI version;
:func:`binaries` groups the platforms by the folder names of one FMI version and joins the
two macOS slices of FMI 2.0's ``darwin64`` into one universal file (:func:`universal`).

The compiler is PyPI's ``ziglang`` (clang with every target's C library headers and stubs):

- Linux: glibc 2.17 or later (``x86_64-linux-gnu.2.17``: the binary takes ``pow`` at its
  GLIBC_2.2.5 version, which today's glibc still provides; a gcc build here needs
  GLIBC_2.29); only libc and libm are linked;
- Windows: the DLL imports only KERNEL32 and the Universal CRT (``api-ms-win-crt-*``,
  Windows 10 and later); zig's mingw-w64 runtime is compiled once (minutes) into the cache;
- macOS: minimum 10.15 (x86_64) and 11.0 (arm64, the first release for Apple silicon).

Reproducible: each compile runs in the sources folder on relative paths, strips debug
information (``-s``: no ``.pdb``; the DLL's import library is left in a scratch folder), and
zig's linkers write no time stamps (the PE header holds a content hash, the Mach-O headers a
fixed date), so two builds are byte-identical. zig's caches go to :func:`cache_dir`, outside
the tree, so a fresh clone reuses what an earlier build compiled.
"""
import os
import platform as _platform
import shutil
import struct
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from hosm_core.errors import HosmError

#: the C flags of every platform (the Python core's doubles: no -ffast-math, no fused
#: multiply-add; only the fmi2 functions exported; -s: no debug information)
CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-fvisibility=hidden",
          "-ffp-contract=off", "-shared", "-s")


class PlatformError(HosmError, ValueError):
    """An unknown platform name, a missing compiler, or a compile that failed."""


@dataclass(frozen=True)
class Platform:
    """One platform: ``key`` is its FMI 3.0 platform tuple."""

    key: str
    zig_target: str
    fmi2_folder: str
    fmi3_folder: str
    suffix: str
    description: str

    @property
    def flags(self):
        """The target-specific flags beside :data:`CFLAGS`."""
        if self.suffix == ".so":
            return ("-fPIC",)
        return ()

    def link_flags(self, model):
        """Linker flags that name the library (macOS keeps its install name inside)."""
        if self.suffix == ".dylib":
            return (f"-Wl,-install_name,@rpath/{model}.dylib",)
        return ()

    @property
    def libs(self):
        return ("-lm",) if self.suffix != ".dll" else ()


_TABLE = (
    Platform("x86_64-linux", "x86_64-linux-gnu.2.17", "linux64", "x86_64-linux", ".so",
             "Linux on x86-64, glibc 2.17 or later"),
    Platform("aarch64-linux", "aarch64-linux-gnu.2.17", "aarch64-linux", "aarch64-linux", ".so",
             "Linux on 64-bit ARM, glibc 2.17 or later"),
    Platform("x86_64-windows", "x86_64-windows-gnu", "win64", "x86_64-windows", ".dll",
             "Windows 10 or later on x86-64 (Universal CRT)"),
    Platform("x86_64-darwin", "x86_64-macos.10.15", "darwin64", "x86_64-darwin", ".dylib",
             "macOS 10.15 or later on Intel"),
    Platform("aarch64-darwin", "aarch64-macos.11.0", "darwin64", "aarch64-darwin", ".dylib",
             "macOS 11.0 or later on Apple silicon"),
)
#: platform key -> :class:`Platform`
PLATFORMS = {p.key: p for p in _TABLE}

#: (system, machine) of this machine -> its platform key
_HOSTS = {("Linux", "x86_64"): "x86_64-linux", ("Linux", "aarch64"): "aarch64-linux",
          ("Windows", "AMD64"): "x86_64-windows", ("Darwin", "x86_64"): "x86_64-darwin",
          ("Darwin", "arm64"): "aarch64-darwin"}


def host():
    """The platform of this machine."""
    key = _HOSTS.get((_platform.system(), _platform.machine()))
    if key is None:
        raise PlatformError(f"this machine ({_platform.system()} {_platform.machine()}) is not "
                            f"one of the platforms {', '.join(PLATFORMS)}")
    return PLATFORMS[key]


def select(spec="all"):
    """The platforms named by ``spec``, in table order.

    ``spec`` is ``"all"``, ``"host"`` (this machine's), or names separated by commas (or a
    sequence of names): platform keys (``x86_64-linux``) or FMI 2.0 folder names (``linux64``;
    ``darwin64`` is both macOS platforms).
    """
    names = spec.split(",") if isinstance(spec, str) else list(spec)
    keys = set()
    for name in (n.strip() for n in names):
        if name == "all":
            keys.update(PLATFORMS)
        elif name == "host":
            keys.add(host().key)
        elif name in PLATFORMS:
            keys.add(name)
        elif any(p.fmi2_folder == name for p in _TABLE):
            keys.update(p.key for p in _TABLE if p.fmi2_folder == name)
        else:
            allowed = ", ".join(["all", "host", *PLATFORMS,
                                 *sorted({p.fmi2_folder for p in _TABLE} - set(PLATFORMS))])
            raise PlatformError(f"platform {name!r}: expected one of {allowed}")
    if not keys:
        raise PlatformError(f"platforms = {spec!r}: expected at least one platform")
    return [p for p in _TABLE if p.key in keys]


def folders(platforms, fmi_version=2):
    """binaries folder name -> the platforms whose binaries go into it (FMI 2 or 3)."""
    out = {}
    for p in platforms:
        out.setdefault(p.fmi2_folder if fmi_version == 2 else p.fmi3_folder, []).append(p)
    return out


# --- the compiler ------------------------------------------------------------------------

def zig():
    """The zig executable of PyPI's ``ziglang`` package."""
    try:
        import ziglang
    except ImportError:
        raise PlatformError("the native FMUs are compiled by zig: pip install ziglang "
                            "(a dependency of hosm)") from None
    exe = Path(ziglang.__file__).resolve().parent / ("zig.exe" if os.name == "nt" else "zig")
    if not exe.is_file():
        raise PlatformError(f"ziglang is installed but {exe} is missing: reinstall ziglang")
    return exe


def zig_version():
    """The version of PyPI's ziglang (decides the binaries: part of every GUID)."""
    from importlib.metadata import version
    return version("ziglang")


def cache_dir():
    """zig's cache, outside the tree: ``$HOSM_ZIG_CACHE`` or ``~/.cache/hosm-zig``. The
    first Windows build compiles the mingw-w64 runtime into it; later builds reuse it."""
    env = os.environ.get("HOSM_ZIG_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "hosm-zig"


def zig_env():
    """The environment of a zig run: both of its caches in :func:`cache_dir`."""
    env = dict(os.environ)
    cache = str(cache_dir())
    env["ZIG_GLOBAL_CACHE_DIR"] = cache
    env["ZIG_LOCAL_CACHE_DIR"] = cache
    return env


def command(p, model, out_name, extra=()):
    """The zig command that compiles ``all.c`` (run in the sources folder) for ``p``."""
    return [str(zig()), "cc", "-target", p.zig_target, *CFLAGS, *p.flags, *extra, "-I", ".",
            *p.link_flags(model), "-o", out_name, "all.c", *p.libs]


def compile_binary(sources, p, out, model=None):
    """Compile ``sources/all.c`` into the shared library ``out`` for platform ``p``.

    The compile runs in a scratch copy of ``sources`` on relative paths (so no path of this
    machine enters the binary, and the import library zig writes beside a DLL stays there).

    Raises
    ------
    PlatformError
        zig missing, or the compile failed (with the tail of zig's output).
    """
    sources, out = Path(sources), Path(out)
    model = model or out.stem
    with tempfile.TemporaryDirectory(prefix=f"hosm_zig_{p.key}_") as work:
        src = Path(work) / "src"
        shutil.copytree(sources, src)
        name = model + p.suffix
        cmd = command(p, model, name)
        proc = subprocess.run(cmd, cwd=src, env=zig_env(), capture_output=True, text=True)
        if proc.returncode != 0 or not (src / name).is_file():
            tail = "\n".join((proc.stderr or proc.stdout).strip().splitlines()[-25:])
            raise PlatformError(f"zig cc -target {p.zig_target} failed on {sources}/all.c "
                                f"(exit status {proc.returncode}):\n{tail}")
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(src / name, out)
    return out


# --- universal (fat) Mach-O files ------------------------------------------------------------

_FAT_MAGIC = 0xCAFEBABE
_MH_MAGIC_64 = 0xFEEDFACF
#: cputype -> log2 of the slice alignment (the page size: 4 KiB Intel, 16 KiB ARM), as lipo
_ALIGN = {0x01000007: 12, 0x0100000C: 14}


def universal(slices):
    """One universal Mach-O file (``fat_header`` + ``fat_arch`` records, big-endian, each slice
    at a multiple of its page size, ordered by alignment) from thin 64-bit Mach-O files:
    what ``lipo -create`` writes (tests/test_native_platforms.py compares it with Debian's
    llvm-lipo byte for byte)."""
    thin = []
    for data in slices:
        magic, cputype, cpusubtype = struct.unpack_from("<III", data)
        if magic != _MH_MAGIC_64 or cputype not in _ALIGN:
            raise PlatformError(f"not a 64-bit Intel or ARM Mach-O file (magic {magic:#x}, "
                                f"cputype {cputype:#x})")
        thin.append((_ALIGN[cputype], cputype, cpusubtype, data))
    thin.sort(key=lambda s: (s[0], s[1]))
    header = struct.pack(">II", _FAT_MAGIC, len(thin))
    offset = len(header) + 20 * len(thin)
    records, body = [], []
    for align, cputype, cpusubtype, data in thin:
        start = -(-offset // (1 << align)) * (1 << align)
        body.append(b"\0" * (start - offset) + data)
        records.append(struct.pack(">IIIII", cputype, cpusubtype, start, len(data), align))
        offset = start + len(data)
    return header + b"".join(records) + b"".join(body)


def macho_cputypes(data):
    """The cputypes of a 64-bit Mach-O file, thin or universal (empty for anything else)."""
    if data[:4] == struct.pack(">I", _FAT_MAGIC):
        n = struct.unpack_from(">I", data, 4)[0]
        return {struct.unpack_from(">I", data, 8 + 20 * i)[0] for i in range(n)}
    if len(data) >= 8 and struct.unpack_from("<I", data)[0] == _MH_MAGIC_64:
        return {struct.unpack_from("<I", data, 4)[0]}
    return set()


#: architecture of a platform key -> Mach-O cputype
_CPUTYPE = {"x86_64": 0x01000007, "aarch64": 0x0100000C}


def holds(p, data):
    """True if ``data``, the binary in ``p``'s folder, has ``p``'s code (a macOS file must
    hold ``p``'s slice: FMI 2.0's darwin64 is shared by two platforms)."""
    if p.suffix != ".dylib":
        return bool(data)
    return _CPUTYPE[p.key.split("-")[0]] in macho_cputypes(data)


def binaries(sources, model, platforms, fmi_version=2, jobs=None):
    """Compile ``sources/all.c`` for ``platforms``: archive path
    (``binaries/<folder>/<model><suffix>``) -> bytes, with the folder names of FMI 2 or 3.
    A folder that holds several platforms (FMI 2.0's ``darwin64``) gets one universal file.
    The compiles run in parallel (``jobs``, default the number of CPUs)."""
    from concurrent.futures import ThreadPoolExecutor
    platforms = list(platforms)
    with tempfile.TemporaryDirectory(prefix=f"hosm_bin_{model}_") as work:
        def one(p):
            return p.key, compile_binary(sources, p, Path(work) / p.key / (model + p.suffix),
                                         model).read_bytes()
        with ThreadPoolExecutor(max_workers=jobs or os.cpu_count() or 1) as pool:
            built = dict(pool.map(one, platforms))
    out = {}
    for folder, group in folders(platforms, fmi_version).items():
        data = [built[p.key] for p in group]
        suffix = group[0].suffix
        out[f"binaries/{folder}/{model}{suffix}"] = data[0] if len(data) == 1 else universal(data)
    return out


def describe():
    """What decides the binaries, for an FMU's GUID: the compiler version, flags and the
    table (a change of any rebuilds every FMU)."""
    rows = [f"ziglang {zig_version()}", " ".join(CFLAGS)]
    rows += [f"{p.key} {p.zig_target} {p.fmi2_folder} {p.fmi3_folder} {p.suffix} "
             f"{' '.join(p.flags + p.link_flags('M') + p.libs)}" for p in _TABLE]
    return "\n".join(rows)
