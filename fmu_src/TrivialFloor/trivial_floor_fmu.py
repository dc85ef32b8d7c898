"""TrivialFloor FMU: y = u and nothing else.

The benchmarks run it next to the real FMUs: its cost per FMI call is what the FMI boundary
(fmpy -> C wrapper -> Python) costs by itself, the floor under every pythonfmu FMU.
It uses pythonfmu directly, without the project's adapter or hosm_core.
"""
import builtins

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real

# pythonfmu 0.7.0's findClass re-executes this file at every fmi2Instantiate and then
# Py_DECREFs this module's __dict__, which it only borrowed: one extra reference per
# execution keeps the dict alive (see hosm_fmu_adapter.py).
builtins.__dict__.setdefault("_pythonfmu_module_keepalive", []).append(globals())


# pythonfmu 0.7.0 re-executes this file (with separate locals) every time it instantiates the
# FMU, then drops a reference to this module's globals that it never took. Give it back, or the
# module's namespace is freed after a few instances and the host crashes.
if locals() is not globals():
    import ctypes
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(globals()))


class TrivialFloor(Fmi2Slave):
    """One Real input ``u``, one Real output ``y = u`` (published by each doStep)."""

    description = "y = u: the floor cost of a pythonfmu FMU"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input,
                                    variability=Fmi2Variability.continuous,
                                    description="input"))
        self.register_variable(Real("y", causality=Fmi2Causality.output,
                                    variability=Fmi2Variability.continuous,
                                    initial=Fmi2Initial.exact, description="y = u"))

    def do_step(self, current_time, step_size):
        self.y = self.u
        return True
