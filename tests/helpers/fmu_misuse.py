"""Every failure path of the pythonfmu FMUs: one table for the strict tests and the crash runs.

Each case drives one FMU through fmpy's FMU2Slave (logging on) up to one call that FMI 2.0 or the
model forbids, and names that call and the text its one logged line must contain. The same case
runs in-process in ``tests/test_fmu_strict.py`` and, here, one per fresh process that then exits
without fmi2FreeInstance (as a host may after fmi2Fatal):

    PYTHONPATH=tests python -m helpers.fmu_misuse run UNZIPDIR CASE   one case in this
                                                                       process; one line
    PYTHONPATH=tests python -m helpers.fmu_misuse soak BUILD_DIR [-n 50] [--jobs 2]
                                                  [--repro FMI_ABUSE_PY]

``soak`` runs every case ``-n`` times, each in a fresh process, and (with ``--repro``) every case
of the shared reproducer ``fmi_abuse.py`` as many times, and prints the crash count per case.
Each run is one child process of :mod:`hosm.isolation` (the project's one isolation helper). A
run counts as a crash when its exit status is not 0, when it gave no result line, or when
its exit check says that pythonfmu's runtime still held its interpreter guard when the interpreter
finalized (``pyState: set``: the state in which its exit path touches freed memory; see
``guard_exit`` in ``fmu_src/pythonfmu_workarounds.py``).
"""
import argparse
import atexit
import concurrent.futures
import csv
import ctypes
import math
import os
import shutil
import struct
import subprocess
import sys
import time
from ctypes import byref
from pathlib import Path

#: HosmController's ``u``: its value reference is its row in interface.csv (the build numbers
#: the rows from 0), read here so that a new parameter row does not break the expected line
with open(Path(__file__).resolve().parents[2] / "fmu_src" / "HosmController" / "interface.csv",
          newline="", encoding="utf-8") as _table:
    _CONTROL_VR = [row["name"] for row in csv.DictReader(_table)].index("u")

FATAL = 4
ERROR = 3
H = 1e-3
LOG = []  # (instance name, status, message) of every FMU of this process


class Unit:
    """One FMU2Slave with logging on, its value references and its logged (status, text)."""

    def __init__(self, unzipdir, name="c"):
        from fmpy import read_model_description
        from fmpy.fmi1 import calloc, free
        from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE,
                               fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                               fmi2CallbackLoggerTYPE)
        from fmpy.logging import addLoggerProxy
        md = read_model_description(str(Path(unzipdir) / "modelDescription.xml"))
        self.model = md.modelName
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.name = name
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(callbacks))
        self.callbacks = callbacks  # the C side keeps a pointer to them
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipdir),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=callbacks, loggingOn=True)

    @staticmethod
    def _log(env, instance, status, category, message):
        # fmpy's logger proxy calls the callback registered last, whichever instance logs:
        # one list for all, told apart by the instance name
        LOG.append((instance.decode("utf-8", errors="replace"), status,
                    message.decode("utf-8", errors="replace")))

    @property
    def records(self):
        return [(s, m) for i, s, m in LOG if i == self.name]

    def errors(self):
        return [m for s, m in self.records if s == ERROR]

    def setup(self, **params):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**params)

    def init(self, **params):
        self.setup(**params)
        self.fmu.exitInitializationMode()

    def set(self, **values):
        for name, value in values.items():
            kind = type(value)
            setter = {float: self.fmu.setReal, int: self.fmu.setInteger,
                      bool: self.fmu.setBoolean}[kind]
            setter([self.vr[name]], [value])

    def get(self, name):
        return self.fmu.getReal([self.vr[name]])[0]


def _corrupt(u, how):
    """Serialized state of ``u`` after two steps, spoiled as ``how`` says."""
    u.init()
    u.fmu.doStep(0.0, H)
    u.fmu.doStep(H, H)
    raw = bytearray(u.fmu.serializeFMUstate(u.fmu.getFMUstate()))
    name_len = struct.unpack_from("<H", raw, 10)[0]
    if how == "checksum":
        raw[-1] ^= 0x01
    elif how == "truncated":
        raw = raw[:-5]
    elif how == "magic":
        raw[0:8] = b"NOTHOSM!"
    elif how == "model":
        other = b"KinematicCar"
        raw = raw[:10] + struct.pack("<H", len(other)) + other + raw[12 + name_len:]
    return bytes(raw)


# name -> (model, action, the failing call's name in the log, text of the logged line).
# The action does everything up to and including the one call that must fail.
CASES = {
    # --- life cycle ------------------------------------------------------------------------
    "dostep_before_init": ("HosmController", lambda u: u.fmu.doStep(0.0, H),
                           "fmi2DoStep", "called in state instantiated: expected state "
                           "stepComplete"),
    "dostep_in_initialization_mode": ("HosmController",
                                      lambda u: (u.setup(), u.fmu.doStep(0.0, H)),
                                      "fmi2DoStep", "called in state initializationMode"),
    "dostep_after_terminate": ("HosmController",
                               lambda u: (u.init(), u.fmu.doStep(0.0, H), u.fmu.terminate(),
                                          u.fmu.doStep(H, H)),
                               "fmi2DoStep", "called in state terminated"),
    "dostep_after_failure": ("HosmController",
                             lambda u: (u.init(), _quietly(u.fmu.doStep, 0.0, 0.0),
                                        u.fmu.doStep(0.0, H)),
                             "fmi2DoStep", "called in state error: expected state stepComplete "
                             "(the instance failed before: fmi2DoStep at t = 0.0: "
                             "communicationStepSize = 0.0"),
    "terminate_before_init": ("HosmController", lambda u: u.fmu.terminate(),
                              "fmi2Terminate", "called in state instantiated"),
    "terminate_twice": ("HosmController",
                        lambda u: (u.init(), u.fmu.terminate(), u.fmu.terminate()),
                        "fmi2Terminate", "called in state terminated"),
    "setup_after_init": ("HosmController",
                         lambda u: (u.init(), u.fmu.setupExperiment(startTime=0.0)),
                         "fmi2SetupExperiment", "called in state stepComplete: expected state "
                         "instantiated"),
    "setup_nan_start": ("HosmController", lambda u: u.fmu.setupExperiment(startTime=math.nan),
                        "fmi2SetupExperiment", "startTime = nan: expected a finite number"),
    "setup_stop_before_start": ("HosmController",
                                lambda u: u.fmu.setupExperiment(startTime=1.0, stopTime=0.5),
                                "fmi2SetupExperiment", "stopTime = 0.5: expected a finite number "
                                ">= startTime = 1.0"),
    "enter_without_setup": ("HosmController", lambda u: u.fmu.enterInitializationMode(),
                            "fmi2EnterInitializationMode", "called before fmi2SetupExperiment"),
    "enter_twice": ("HosmController", lambda u: (u.setup(), u.fmu.enterInitializationMode()),
                    "fmi2EnterInitializationMode", "called in state initializationMode"),
    "exit_before_enter": ("HosmController",
                          lambda u: (u.fmu.setupExperiment(startTime=0.0),
                                     u.fmu.exitInitializationMode()),
                          "fmi2ExitInitializationMode", "called in state instantiated: expected "
                          "state initializationMode"),
    # --- the communication step ------------------------------------------------------------
    "zero_step": ("HosmController", lambda u: (u.init(), u.fmu.doStep(0.0, 0.0)),
                  "fmi2DoStep", "communicationStepSize = 0.0: expected a finite number > 0"),
    "negative_step": ("HosmController", lambda u: (u.init(), u.fmu.doStep(0.0, -H)),
                      "fmi2DoStep", "communicationStepSize = -0.001: expected a finite number > 0"),
    "nan_step": ("HosmController", lambda u: (u.init(), u.fmu.doStep(0.0, math.nan)),
                 "fmi2DoStep", "communicationStepSize = nan: expected a finite number > 0"),
    "inf_step": ("HosmController", lambda u: (u.init(), u.fmu.doStep(0.0, math.inf)),
                 "fmi2DoStep", "communicationStepSize = inf: expected a finite number > 0"),
    "nan_time": ("HosmController", lambda u: (u.init(), u.fmu.doStep(math.nan, H)),
                 "fmi2DoStep", "currentCommunicationPoint = nan: expected 0.0 (the start time"),
    "first_point_not_start": ("HosmController", lambda u: (u.init(), u.fmu.doStep(0.5, H)),
                              "fmi2DoStep", "currentCommunicationPoint = 0.5: expected 0.0 (the "
                              "start time of fmi2SetupExperiment"),
    "time_goes_back": ("HosmController",
                       lambda u: (u.init(), u.fmu.doStep(0.0, H), u.fmu.doStep(0.0, H)),
                       "fmi2DoStep", "currentCommunicationPoint = 0.0: expected 0.001 (the "
                       "previous point 0.0 plus the previous step 0.001"),
    "time_skips_a_step": ("HosmController",
                          lambda u: (u.init(), u.fmu.doStep(0.0, H), u.fmu.doStep(2 * H, H)),
                          "fmi2DoStep", "currentCommunicationPoint = 0.002: expected 0.001"),
    # --- variables -------------------------------------------------------------------------
    "setreal_output_instantiated": ("HosmController", lambda u: u.set(u=5.0),
                                    "fmi2SetReal", f"u (value reference {_CONTROL_VR}) is an "
                                    "output: expected no fmi2SetReal on outputs"),
    "setreal_output_initialization": ("HosmController", lambda u: (u.setup(), u.set(u=5.0)),
                                      "fmi2SetReal", "is an output"),
    "setreal_output_running": ("HosmController", lambda u: (u.init(), u.set(u=5.0)),
                               "fmi2SetReal", "is an output"),
    "set_fixed_parameter_running": ("HosmController",
                                    lambda u: (u.init(), u.set(lambda_time=2.0)),
                                    "fmi2SetReal", "lambda_time = 2.0: expected no change "
                                    "after fmi2ExitInitializationMode (a fixed parameter"),
    "set_tunable_parameter_running_rejected": (
        "HosmController", lambda u: (u.init(), u.set(alpha=0.0)),
        "fmi2SetReal", "alpha = 0.0: expected a finite nonzero number"),
    "setreal_input_terminated": ("HosmController",
                                 lambda u: (u.init(), u.fmu.terminate(), u.set(sigma=1.0)),
                                 "fmi2SetReal of sigma", "called in state terminated"),
    "setreal_input_after_failure": ("HosmController",
                                    lambda u: (u.init(), _quietly(u.fmu.doStep, 0.0, 0.0),
                                               u.set(sigma=1.0)),
                                    "fmi2SetReal of sigma", "called in state error"),
    "setinteger_on_real": ("HosmController",
                           lambda u: u.fmu.setInteger([u.vr["alpha"]], [3]),
                           "fmi2SetInteger", "alpha (value reference 2) is of type Real: "
                           "expected fmi2SetReal, not fmi2SetInteger"),
    "setreal_on_integer": ("HosmController", lambda u: u.fmu.setReal([u.vr["r"]], [2.5]),
                           "fmi2SetReal", "r (value reference 0) is of type Integer: expected "
                           "fmi2SetInteger, not fmi2SetReal"),
    "setboolean_on_real": ("HosmController",
                           lambda u: u.fmu.setBoolean([u.vr["alpha"]], [True]),
                           "fmi2SetBoolean", "alpha (value reference 2) is of type Real"),
    "setreal_unknown_vr": ("HosmController", lambda u: (u.init(), u.fmu.setReal([99999], [1.0])),
                           "fmi2SetReal", "value reference 99999: expected one of "
                           "HosmController's value references 0.."),
    "getreal_unknown_vr": ("HosmController", lambda u: (u.init(), u.fmu.getReal([99999])),
                           "fmi2GetReal", "value reference 99999: expected one of"),
    "getreal_instantiated": ("HosmController", lambda u: u.fmu.getReal([u.vr["u"]]),
                             "fmi2GetReal", "called in state instantiated: expected state "
                             "initializationMode or stepComplete or terminated or error"),
    # --- bad parameter, bad input ----------------------------------------------------------
    "bad_parameter_controller": ("HosmController",
                                 lambda u: (u.setup(r=9), u.fmu.exitInitializationMode()),
                                 "fmi2ExitInitializationMode", "r = 9: expected an integer in "
                                 "1..8"),
    "bad_parameter_car": ("KinematicCar",
                          lambda u: (u.setup(l=0.0), u.fmu.exitInitializationMode()),
                          "fmi2ExitInitializationMode", "l = 0.0: expected a finite positive number"),
    "bad_parameter_chain": ("IntegratorChain",
                            lambda u: (u.setup(n=0), u.fmu.exitInitializationMode()),
                            "fmi2ExitInitializationMode", "n = 0: expected an integer in 1..8"),
    "bad_parameter_linear": ("LinearPlant",
                             lambda u: (u.setup(B_2=0.0), u.fmu.exitInitializationMode()),
                             "fmi2ExitInitializationMode", "B = 0 (B_1..B_2 all zero, n = 2): "
                             "expected a nonzero input vector B"),
    "bad_input_controller": ("HosmController",
                             lambda u: (u.init(), u.set(sigma=math.inf), u.fmu.doStep(0.0, H)),
                             "fmi2DoStep at t = 0.0", "sigma = inf at t = 0.0: expected a "
                             "finite measurement"),
    "bad_input_car": ("KinematicCar",
                      lambda u: (u.init(), u.set(u=math.nan), u.fmu.doStep(0.0, H)),
                      "fmi2DoStep at t = 0.0", "u = nan at t = 0.0: expected a finite measurement"),
    "bad_input_chain": ("IntegratorChain",
                        lambda u: (u.init(), u.set(u=-math.inf), u.fmu.doStep(0.0, H)),
                        "fmi2DoStep at t = 0.0", "u = -inf at t = 0.0: expected a finite measurement"),
    "bad_input_linear": ("LinearPlant",
                         lambda u: (u.init(), u.set(u=math.nan), u.fmu.doStep(0.0, H)),
                         "fmi2DoStep at t = 0.0", "u = nan at t = 0.0: expected a finite measurement"),
    # --- FMU state -------------------------------------------------------------------------
    "state_of_another_instance": ("HosmController", lambda u: _other_instance_state(u),
                                  "fmi2SetFMUstate", "FMU state of another instance: expected a "
                                  "state of 'c'"),
    "state_freed": ("HosmController", lambda u: _freed_state(u),
                    "fmi2SetFMUstate", "FMU state freed by fmi2FreeFMUstate"),
    "deserialize_bad_checksum": ("HosmController",
                                 lambda u: u.fmu.deSerializeFMUstate(_corrupt(u, "checksum")),
                                 "fmi2DeSerializeFMUstate", "FMU state payload: expected the "
                                 "SHA-256 in its header (corrupt bytes)"),
    "deserialize_truncated": ("HosmController",
                              lambda u: u.fmu.deSerializeFMUstate(_corrupt(u, "truncated")),
                              "fmi2DeSerializeFMUstate", "bytes (the length in its header; "
                              "truncated or extended bytes)"),
    "deserialize_bad_header": ("HosmController",
                               lambda u: u.fmu.deSerializeFMUstate(_corrupt(u, "magic")),
                               "fmi2DeSerializeFMUstate", "FMU state header b'NOTHOSM!': "
                               "expected b'HOSMFMUS'"),
    "deserialize_other_model": ("HosmController",
                                lambda u: u.fmu.deSerializeFMUstate(_corrupt(u, "model")),
                                "fmi2DeSerializeFMUstate", "FMU state of model 'KinematicCar': "
                                "expected a state of 'HosmController'"),
}


def _quietly(fn, *args):
    """Call ``fn`` and swallow its FMICallException (a failure the case sets up on purpose)."""
    from fmpy.fmi1 import FMICallException
    try:
        fn(*args)
    except FMICallException:
        pass


def _other_instance_state(u):
    u.init()
    other = Unit(u.unzipdir, name="other")
    other.init()
    u.keep = other  # alive until exit, never freed
    u.fmu.setFMUstate(other.fmu.getFMUstate())


def _freed_state(u):
    u.init()
    state = u.fmu.getFMUstate()
    u.fmu.freeFMUstate(state)
    u.fmu.setFMUstate(state)


def run_case(unzipdirs, name):
    """Run case ``name``; return (Unit, the exception raised by its last call or None)."""
    from fmpy.fmi1 import FMICallException
    model = CASES[name][0]
    u = Unit(unzipdirs[model])
    u.unzipdir = unzipdirs[model]
    try:
        CASES[name][1](u)
    except FMICallException as exc:
        return u, exc
    return u, None


# --- the runtime's interpreter guard at exit (the root cause of the exit crash) --------------

def _elf_symbols(path, wanted):
    """st_value of the symbols ``wanted`` in the ELF64 file's .symtab (None if absent)."""
    data = Path(path).read_bytes()
    shoff, = struct.unpack_from("<Q", data, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", data, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize)
                for i in range(shnum)]
    found = dict.fromkeys(wanted)
    for _, sh_type, _, _, offset, size, link, _, _, entsize in sections:
        if sh_type != 2:  # SHT_SYMTAB
            continue
        strtab = sections[link][4]
        for k in range(size // entsize):
            st_name, _, _, _, st_value, _ = struct.unpack_from("<IBBHQQ", data,
                                                               offset + k * entsize)
            end = data.index(b"\0", strtab + st_name)
            sym = data[strtab + st_name:end].decode()
            if sym in found:
                found[sym] = st_value
    return found


def guard_state(so_path):
    """"empty" or "set": pythonfmu's global ``pyState`` (a shared_ptr) in the loaded library."""
    symbols = _elf_symbols(so_path, ("finalizePythonInterpreter", "_ZN12_GLOBAL__N_17pyStateE"))
    if None in symbols.values():
        return "unknown (no symbol table)"
    lib = ctypes.CDLL(str(so_path), mode=os.RTLD_NOLOAD | os.RTLD_NOW)
    base = ctypes.cast(lib.finalizePythonInterpreter, ctypes.c_void_p).value
    base -= symbols["finalizePythonInterpreter"]
    where = base + symbols["_ZN12_GLOBAL__N_17pyStateE"]
    pointer = ctypes.c_uint64.from_address(where).value
    control = ctypes.c_uint64.from_address(where + 8).value
    return "empty" if pointer == 0 and control == 0 else "set"


def _report_guards(unzipdirs):
    # registered before any FMU is loaded, so it runs after the adapter's own exit handler
    # (atexit is last in, first out): it sees what the C++ exit path will see
    for model, d in sorted(unzipdirs.items()):
        for so in sorted((Path(d) / "binaries" / "linux64").glob("*.so")):
            try:
                state = guard_state(so)
            except OSError:
                continue  # this model's library was not loaded by the case
            print(f"pyState {model}: {state}", flush=True)


def case_line(unzip_root, name):
    """Run case ``name`` in this process and return its result line; the instance stays alive
    (never freed) until the process exits, and the guard report runs at exit."""
    unzipdirs = {p.name: p for p in Path(unzip_root).iterdir() if p.is_dir()}
    atexit.register(_report_guards, unzipdirs)
    u, exc = run_case(unzipdirs, name)
    errors = u.errors()
    status = "raised" if exc is not None else "returned"
    KEEP.append(u)  # exit with the instance alive, never freed
    return f"{name}: {status} | {errors[-1] if errors else '(no error logged)'}"


def worker(unzip_root, name):
    print(case_line(unzip_root, name), flush=True)
    sys.exit(0)


KEEP = []


# --- many fresh processes -------------------------------------------------------------------

def extract_all(build_dir, dest):
    """Unzip each model's pythonfmu FMU from ``build_dir`` into ``dest/<model>``."""
    import zipfile
    from hosm import models
    for model in models.names():
        with zipfile.ZipFile(Path(build_dir) / f"{model}.fmu") as z:
            z.extractall(Path(dest) / model)
    return Path(dest)


def _one(job, timeout=120):
    """One fresh process (:mod:`hosm.isolation`): ``("own", root, name)`` runs
    :func:`case_line` there, ``("repro", argv)`` the reproducer's command line. Returns
    (outcome, the result line or None)."""
    from hosm.isolation import run_command, run_function
    if job[0] == "own":
        o = run_function("helpers.fmu_misuse:case_line", job[1:], timeout=timeout)
        return o, (o.value if o.has_value else None)
    o = run_command(job[1], timeout=timeout)
    lines = [ln for ln in o.stdout.strip().splitlines() if not ln.startswith("pyState")]
    return o, (lines[0] if lines else None)


def soak(build_dir, repeat, jobs=2, repro=None, cases=None, unzip_root=None, report=None):
    """Run every case ``repeat`` times, each in a fresh process that exits without freeing.

    ``cases`` limits the run to those names (``fmi_abuse:NAME`` for the reproducer's cases);
    ``report`` is called with each case's row as soon as its runs are done. Returns the rows:
    dicts with case, runs, crashes, the result line of a good run and a sample of a bad one.
    """
    import tempfile
    own = tempfile.mkdtemp(prefix="hosm_misuse_") if unzip_root is None else None
    root = extract_all(build_dir, own) if unzip_root is None else Path(unzip_root)
    plan = [(name, ("own", str(root), name), "own") for name in CASES]
    if repro is not None:
        fmu = str(Path(build_dir).resolve() / "HosmController.fmu")
        names = subprocess.run([sys.executable, "-c",
                                "import runpy, sys; sys.argv = ['x']; "
                                f"g = runpy.run_path({str(repro)!r}, run_name='x'); "
                                "print(' '.join(g['CASES']))"],
                               capture_output=True, text=True, check=True).stdout.split()
        plan += [(f"fmi_abuse:{name}", ("repro", [sys.executable, str(repro), fmu, name]),
                  "repro") for name in names]
    if cases is not None:
        plan = [p for p in plan if p[0] in cases]
    rows = []
    try:
        pool = concurrent.futures.ThreadPoolExecutor(jobs)
        try:
            # every run submitted at once: the pool never waits for a case's last run alone
            runs = [[pool.submit(_one, job) for _ in range(repeat)] for _, job, _ in plan]
            for (name, _, kind), futures in zip(plan, runs):
                row = {"case": name, "runs": 0, "crashes": 0, "sample": None, "line": None}
                for o, line in (f.result() for f in futures):
                    row["runs"] += 1
                    bad = o.crashed or not line
                    if kind == "own" and not bad:
                        guards = [ln for ln in o.stdout.splitlines() if ln.startswith("pyState ")]
                        bad = not guards or any(not ln.endswith(": empty") for ln in guards)
                        bad = bad or not line.startswith(name + ":")
                    if bad:
                        row["crashes"] += 1
                        row["sample"] = row["sample"] or {"how": o.how(),
                                                          "stdout": o.stdout[-2000:],
                                                          "stderr": o.stderr[-2000:]}
                    elif row["line"] is None:
                        row["line"] = line
                rows.append(row)
                if report is not None:
                    report(row)
        finally:
            pool.shutdown(cancel_futures=True)  # an interrupted soak starts no more runs
    finally:
        if own is not None:
            shutil.rmtree(own, ignore_errors=True)
    return rows


def _print_row(row):
    print(f"{row['case']:45s} runs {row['runs']:4d}  crashes {row['crashes']:3d}  "
          f"{(row['line'] or '')[:90]}", flush=True)
    if row["sample"]:
        print(f"    bad run: {row['sample']}", flush=True)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="one case in this process (exits without freeing)")
    r.add_argument("unzip_root")
    r.add_argument("case", choices=sorted(CASES))
    s = sub.add_parser("soak", help="every case N times, each in a fresh process")
    s.add_argument("build_dir")
    s.add_argument("-n", type=int, default=50, help="runs per case (default %(default)s)")
    s.add_argument("--jobs", type=int, default=2)
    s.add_argument("--repro", help="also every case of this fmi_abuse.py, N times each")
    s.add_argument("--cases", nargs="+", help="only these cases (fmi_abuse:NAME for the "
                   "reproducer's)")
    args = parser.parse_args(argv)
    if args.command == "run":
        worker(args.unzip_root, args.case)
        return 0
    t0 = time.perf_counter()
    rows = soak(args.build_dir, args.n, args.jobs, args.repro, args.cases, report=_print_row)
    total = sum(r["runs"] for r in rows)
    crashes = sum(r["crashes"] for r in rows)
    print(f"{len(rows)} cases, {total} fresh processes, each exiting without fmi2FreeInstance: "
          f"{crashes} crashes ({time.perf_counter() - t0:.0f} s)")
    return 1 if crashes else 0


if __name__ == "__main__":
    sys.exit(main())
