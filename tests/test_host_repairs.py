"""A user's own pythonfmu FMU that lacks the workaround call still runs in hosm's masters.

The plant is written the way a user might: its model class in a helper module bundled beside
the script, and a script (outside the tree, no ``keep_alive``) that only names a subclass.
Such a script's module namespace has no function of its own holding a reference to it, so the
reference pythonfmu 0.7.0 drops at each fmi2Instantiate (``pythonfmu_workarounds.keep_alive``)
frees it at the first instantiation: a second instantiation in the same process then fails or
crashes (the control below, through fmpy's FMU2Slave). ``hosm.master``, ``run_libcosim`` and
``run_ecos`` instantiate through ``HostRepairs`` and run it many times in one process; under
``hosm.master`` a raising ``do_step`` (fmi2Fatal, references dropped by pythonfmu's handler)
ends the run with an FMUError, and the process still exits 0.

Each check runs in a fresh process, so a crash is a failed assertion, not a dead test run.
"""
import json
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.fmus, pytest.mark.tools,  # libcosim, Ecos
              pytest.mark.xdist_group("host_repairs")]  # one worker: the module fixtures once (conftest)

BASE = '''
from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real


class LagBase(Fmi2Slave):
    """y' = (u - y) / T, explicit Euler, y(0) = y0; do_step raises from t >= fail_after >= 0."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y0, self.T, self.fail_after, self.u, self.y = 1.0, 0.5, -1.0, 0.0, 1.0
        for name in ("y0", "T", "fail_after"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output,
                                    initial=Fmi2Initial.exact))

    def exit_initialization_mode(self):
        self.y = self.y0

    def do_step(self, current_time, step_size):
        if 0.0 <= self.fail_after <= current_time:
            raise RuntimeError(f"the plant failed at t = {current_time}")
        self.y += step_size * (self.u - self.y) / self.T
        return True
'''

SCRIPT = '''
"""A user's plant script: the model is in lag_base.py, bundled beside it."""
from lag_base import LagBase


class UserLag(LagBase):
    """First-order lag."""
'''

H, N = 0.01, 10  # communication step and steps of every run: t = 0 .. 0.1 s

MASTER = '''
import json, sys
from hosm.master import FMUError, cosimulate
from fmu_src.pythonfmu_workarounds import _state
fmu, good, bad = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
ys, errors = [], []
def run(**params):
    return cosimulate({"p": fmu}, [], %(h)r, %(n)d * %(h)r, start_values={"p": params},
                      record=[("p", "y")])["p.y"][-1]
for _ in range(good):
    ys.append(float(run(y0=2.0, T=0.25)))
for _ in range(bad):
    try:
        run(fail_after=0.05)
    except FMUError as exc:
        errors.append(str(exc))
for _ in range(5):
    ys.append(float(run(y0=2.0, T=0.25)))
print(json.dumps({"ys": ys, "errors": errors, "repairs": _state().host_repairs}))
''' % {"h": H, "n": N}

PLAIN = '''
import sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
fmu = sys.argv[1]
md = read_model_description(fmu)
for i in range(5):
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu), instanceName="p",
                  modelIdentifier=md.coSimulation.modelIdentifier)
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    s.doStep(0.0, 0.01)
    s.terminate()
    s.freeInstance()
    print("instance", i, "ran", flush=True)
'''

OTHER = '''
import json, sys
from hosm.toolchains import ecos, libcosim
fmu, tool = sys.argv[1], sys.argv[2]
run = libcosim.run_libcosim if tool == "libcosim" else \\
    (lambda *a: ecos.run_ecos(*a, isolate=False))
ys = []
for _ in range(6):  # two instances of the same FMU in each run
    r = run({"a": fmu, "b": fmu}, [("a", "y", "b", "u")], {"a": {"T": 0.25, "y0": 2.0}},
            %(h)r, %(n)d * %(h)r, [("b", "y")])
    ys.append(float(r["b.y"][-1]))
print(json.dumps({"ys": ys}))
''' % {"h": H, "n": N}


def euler(y0, T, u=0.0, n=N, h=H):
    """The plant's own recursion, in the same operations as its do_step."""
    y = y0
    for _ in range(n):
        y += h * (u - y) / T
    return y


def jacobi_b(n=N, h=H):
    """b.y after n Jacobi steps of a (y0 = 2, T = 0.25, u = 0) -> b (y0 = 1, T = 0.5): b's
    input over step k is a's output at t_k."""
    a, b = 2.0, 1.0
    for _ in range(n):
        a, b = a + h * (0.0 - a) / 0.25, b + h * (a - b) / 0.5
    return b


@pytest.fixture(scope="module")
def user_fmu(tmp_path_factory):
    """The plant built by plain ``pythonfmu build`` from a folder outside the tree."""
    src = tmp_path_factory.mktemp("user_plant")
    (src / "lag_base.py").write_text(BASE)
    (src / "user_lag.py").write_text(SCRIPT)
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(src / "user_lag.py"),
                    "-d", str(src), str(src / "lag_base.py")], check=True, capture_output=True,
                   timeout=300)
    return src / "UserLag.fmu"


def _child(code, *args):
    return subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True,
                          text=True, timeout=600, stdin=subprocess.DEVNULL)


def test_without_repairs_the_second_instantiation_fails(user_fmu):
    proc = _child(PLAIN, user_fmu)
    ran = proc.stdout.count(" ran")
    assert ran < 5, "the defect did not show: the control cannot tell the repairs apart"
    assert ran >= 1, proc.stderr[-2000:]


def test_hosm_master_runs_a_user_fmu_without_the_call_many_times(user_fmu):
    good, bad = 30, 10
    proc = _child(MASTER, user_fmu, good, bad)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["ys"] == [euler(2.0, 0.25)] * (good + 5)
    assert len(out["errors"]) == bad
    assert all("the plant failed at t = 0.05" in e for e in out["errors"]), out["errors"][0]
    # one namespace reference given back per instantiation, the failed runs' included
    assert out["repairs"] == {"user_lag": good + bad + 5}


@pytest.mark.parametrize("tool", ["libcosim", "ecos"])
def test_external_masters_run_a_user_fmu_without_the_call(user_fmu, tool):
    proc = _child(OTHER, user_fmu, tool)
    assert proc.returncode == 0, proc.stderr[-3000:]
    ys = json.loads(proc.stdout.strip().splitlines()[-1])["ys"]
    # the same digits every run; the recursion's to a few rounding errors (libcosim passes
    # steps computed from integer nanoseconds)
    assert len(ys) == 6 and len(set(ys)) == 1, ys
    assert abs(ys[0] - jacobi_b()) <= 4 * sys.float_info.epsilon * jacobi_b(), ys[0]
