"""Test support for the native FMUs on every platform that runs here: our C master
(``master.c`` + ``fmi2_host.h``) built by zig for a platform, the command that runs it there
(natively, under qemu-aarch64-static, under wine), and the scripts it runs: a scenario's
closed loop (parameters read from the scenario file by :mod:`hosm.scenario`) and FMI misuse
and bad-parameter cases.

A missing runner is a failure with the command that installs it, never a skip.
"""
import os
import shutil
import struct
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from hosm import cmaster
from hosm.builder import native, platforms

#: the C hosts' sources, and the folder of the host library they include (fmi2_load.h)
NATIVE = Path(__file__).resolve().parent.parent / "native"
HOST_LIBRARY = cmaster.HOST_LIBRARY.parent
MASTER = NATIVE / "master.c"
THREADS = NATIVE / "threads.c"
INSTALL = "tools/install_cross_runners.sh (as root), or: apt-get install --no-install-recommends"

#: platform key -> (Debian packages of its runner, the runner's executables)
RUNNERS = {
    "x86_64-linux": ((), ()),
    "aarch64-linux": (("qemu-user-static", "libc6-arm64-cross"),
                      ("qemu-aarch64-static", "/usr/aarch64-linux-gnu/lib/ld-linux-aarch64.so.1")),
    "x86_64-windows": (("wine", "wine64"), ("wine",)),
}
WINEPREFIX = Path(os.environ.get("HOSM_WINEPREFIX")
                  or Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
                  / "hosm-wine")


def require(key):
    """Fail (not skip) when the runner of platform ``key`` is not installed."""
    packages, tools = RUNNERS[key]
    missing = [t for t in tools if not (Path(t).exists() if t.startswith("/") else
                                        shutil.which(t))]
    if missing:
        pytest.fail(f"{key}: {', '.join(missing)} not found; the {key} binaries run under "
                    f"it: install with {INSTALL} {' '.join(packages)}", pytrace=False)


def require_tool(tool, package):
    if shutil.which(tool) is None:
        pytest.fail(f"{tool} not found: install with {INSTALL} {package}", pytrace=False)
    return tool


def host_path(key, path):
    """``path`` as the program on platform ``key`` sees it (wine: drive Z: is /)."""
    path = str(Path(path).resolve())
    return "Z:" + path.replace("/", "\\") if key == "x86_64-windows" else path


def command(key, exe, *args):
    """The command line and environment that run ``exe`` (built for ``key``) here."""
    env = dict(os.environ)
    args = [host_path(key, a) if isinstance(a, Path) else str(a) for a in args]
    if key == "aarch64-linux":
        return ["qemu-aarch64-static", "-L", "/usr/aarch64-linux-gnu", str(exe), *args], env
    if key == "x86_64-windows":
        env.update(WINEPREFIX=str(WINEPREFIX), WINEDEBUG="-all",
                   WINEDLLOVERRIDES="mscoree,mshtml=")
        return ["wine", str(exe), *args], env
    return [str(exe), *args], env


def build_master(key, out_dir):
    """Our C master, built by zig for platform ``key`` with the FMUs' flags."""
    p = platforms.PLATFORMS[key]
    exe = Path(out_dir) / f"master-{key}{'.exe' if p.suffix == '.dll' else ''}"
    # the FMUs' flags but -shared: zig then reuses the C runtime it built for the FMUs (a
    # flag of its own, such as dropping -fvisibility=hidden, costs minutes of mingw-w64
    # runtime on the first win64 build)
    flags = [f for f in platforms.CFLAGS if f != "-shared"]
    cmd = [str(platforms.zig()), "cc", "-target", p.zig_target, *flags, "-I", str(HOST_LIBRARY),
           "-I", str(native.fmi_headers_dir()), "-o", str(exe), str(MASTER)]
    if p.suffix == ".so":
        cmd += ["-lm", "-ldl"]
    proc = subprocess.run(cmd, env=platforms.zig_env(), capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return exe


def run_master(key, exe, script, timeout=600):
    """Run ``script`` (a Path) through the master of ``key``: its output lines."""
    cmd, env = command(key, exe, script)
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, (cmd, proc.stdout[-2000:], proc.stderr[-2000:])
    return proc.stdout.replace("\r\n", "\n").splitlines()


def extract_binaries(fmu_folder, key, dest):
    """model name -> (path of its binary for platform ``key``, GUID), from the FMUs."""
    p = platforms.PLATFORMS[key]
    out = {}
    for fmu in sorted(Path(fmu_folder).glob("*.fmu")):
        model = fmu.stem
        entry = f"binaries/{p.fmi2_folder}/{model}{p.suffix}"
        with zipfile.ZipFile(fmu) as z:
            z.extract(entry, dest)
        out[model] = (Path(dest) / entry, read_model_description(str(fmu)).guid)
    return out


def bits(x):
    """The 16 hex digits of the double ``x``'s IEEE bits (the scripts' number format)."""
    return f"{struct.unpack('<Q', struct.pack('<d', float(x)))[0]:016x}"


def from_bits(text):
    return struct.unpack("<d", struct.pack("<Q", int(text, 16)))[0]


class Script:
    """The lines of a master script, with the variables of each loaded model."""

    def __init__(self, key, binaries):
        self.key, self.binaries, self.lines, self.vars = key, binaries, [], {}

    def load(self, inst, model):
        path, guid = self.binaries[model]
        self.lines.append(f"load {inst} {host_path(self.key, path)} {guid}")
        fmu_vars = native.rows(model)
        self.vars[inst] = {v.name: (i, v.type) for i, (v, _) in enumerate(fmu_vars)}

    def set(self, inst, name, value):
        vr, kind = self.vars[inst][name]
        if kind == "Real":
            self.lines.append(f"setr {inst} {vr} {bits(value)}")
        elif kind == "Integer":
            self.lines.append(f"seti {inst} {vr} {int(value)}")
        else:
            self.lines.append(f"setb {inst} {vr} {int(bool(value))}")

    def add(self, *words):
        self.lines.append(" ".join(str(w) for w in words))

    def vr(self, inst, name):
        return self.vars[inst][name][0]

    def write(self, path):
        Path(path).write_text("\n".join(self.lines) + "\n")
        return Path(path)


def closed_loop(script, models, parameters, connections, order, record, tau, steps):
    """The master's part of ``hosm.master.cosimulate``: set up, set the parameters, enter,
    pull in the stepping order, exit, then Gauss-Seidel at t = k tau."""
    for inst in order:
        script.load(inst, models[inst])
    for inst in order:
        script.add("setup", inst)
        for name, value in parameters.get(inst, {}).items():
            script.set(inst, name, value)
        script.add("enter", inst)
    for s, sv, d, dv in connections:
        script.add("connect", s, script.vr(s, sv), d, script.vr(d, dv))
    for inst in order:
        script.add("pull", inst)
    for inst in order:
        script.add("exit", inst)
    for inst, var in record:
        script.add("record", inst, script.vr(inst, var))
    script.add("loop", bits(tau), steps)
    return script


def scenario_script(key, binaries, s):
    """The script of scenario ``s`` (a :class:`hosm.scenario.Scenario`) over its horizon."""
    from hosm_core.closed_loop import step_count
    script = Script(key, binaries)
    return closed_loop(script, s.models, s.parameters, s.connections, s.order, s.record,
                       s.tau, step_count(s.tau, s.stop))


def rows(lines, n_cols):
    """The loop's rows as an array (steps + 1, n_cols); fails on a failed loop."""
    failed = [line for line in lines if line.startswith("loop failed")]
    assert not failed, failed
    data = [line.split()[2:] for line in lines if line.startswith("row ")]
    assert data and all(len(r) == n_cols for r in data)
    return np.array([[from_bits(x) for x in r] for r in data])


def ulp_distance(a, b):
    """|a - b| in units in the last place, elementwise (0 for equal bits)."""
    def ordered(x):
        i = np.ascontiguousarray(x, dtype=float).view(np.int64)
        return np.where(i < 0, np.int64(-2**63) - i, i)
    return np.abs(ordered(a) - ordered(b))


def _action(script, action):
    """One FMI call of a misuse case, on instance ``c``: (call, *arguments); a variable is
    named (or an int value reference), a value is written by the call's own type."""
    call, *args = action
    if call in ("enter", "exit", "terminate", "reset", "setup"):
        script.add(call, "c")
    elif call == "step":
        script.add("step", "c", bits(args[0]), bits(args[1]))
    elif call == "set":
        script.set("c", *args)
    else:  # setr/seti/getr on a given reference, whatever its type
        vr = args[0] if isinstance(args[0], int) else script.vr("c", args[0])
        if call == "getr":
            script.add("getr", "c", vr)
        else:
            script.add(call, "c", vr, bits(args[1]) if call == "setr" else int(args[1]))


def misuse_script(key, binaries, cases):
    """Each case (model, parameters, actions) on a fresh instance ``c``: set up, set the
    parameters, enter and exit initialization, the actions (:func:`_action`), then fmi2Reset,
    a new initialization and one step (the instance recovers), and free. A case whose
    parameters are a string is an fmi2Instantiate with that GUID."""
    script = Script(key, binaries)
    for model, params, actions in cases:
        script.add("#", "case", model)
        if isinstance(params, str):
            path, _ = binaries[model]
            script.add("load", "c", host_path(key, path), params)
            script.add("free", "c")
            continue
        script.load("c", model)
        script.add("setup", "c")
        for name, value in params.items():
            script.set("c", name, value)
        script.add("enter", "c")
        script.add("exit", "c")
        for action in actions:
            _action(script, action)
        outputs = [v.name for v, _ in native.rows(model) if v.causality == "output"]
        for action in (("reset",), ("setup",), ("enter",), ("exit",), ("step", 0.0, 1e-3),
                       ("getr", outputs[0])):
            _action(script, action)
        script.add("free", "c")
    return script


def cases_by_line(lines):
    """The master's output cut at each case's ``load c``: one list of lines per case."""
    out = []
    for line in lines:
        if line == "load c":
            out.append([])
        if out:
            out[-1].append(line)
    return out
