"""Shared by the sweep tests: faults to inject while a sweep runs.

- :class:`WorkerKiller`: SIGKILL a worker process with a point in flight;
- :func:`crashing_plant`: a user's C plant FMU (tests/helpers/user_plants.py's mass-spring-damper,
  compiled with gcc) whose fmi2DoStep raises SIGSEGV in its host when its parameter d0 is
  :data:`CRASH_D0`, and a scenario of the controller on it (written by hosm init-scenario's
  function): a point that kills whatever process runs it.
"""
import os
import signal
from pathlib import Path

from helpers import user_plants

#: the plant's d0 at which its fmi2DoStep crashes the process (SIGSEGV)
CRASH_D0 = 13.0


class WorkerKiller:
    """``on_result`` callback of ``hosm.sweep.run_sweep`` that SIGKILLs the process of a worker
    with a point in flight, once, at the first result that comes while a worker has one (on a
    quiet machine the first chunks can all be done before the first result is handled);
    ``killed`` then holds its ``pid`` and how many tasks it had ``in_flight``, ``written`` the
    ids written up to the kill."""

    def __init__(self):
        self.killed = {}
        self.written = []

    def __call__(self, row, client):
        if self.killed:
            return
        self.written.append(row["id"])
        busy = [(addr, len(keys)) for addr, keys in client.processing().items() if keys]
        if not busy:
            return
        addr, in_flight = busy[0]
        pid = client.run(os.getpid, workers=[addr])[addr]
        os.kill(pid, signal.SIGKILL)
        self.killed.update(pid=pid, in_flight=in_flight)


def crashing_plant(folder):
    """Build the crashing plant in ``folder`` and write ``folder/crash.toml`` (controller on
    it, sigma = x, tau = 1e-3, horizon 1 s); return the scenario's path."""
    from hosm.init_scenario import write
    folder = Path(folder)
    source = user_plants.C_SOURCE.replace(
        "#include <math.h>", "#include <math.h>\n#include <signal.h>").replace(
        "    if (!(step > 0)) return fmi2Error;",
        "    if (!(step > 0)) return fmi2Error;\n"
        f"    if (p->r[D0] == {CRASH_D0!r}) raise(SIGSEGV);")
    assert "raise(SIGSEGV)" in source
    fmu = user_plants.build_c(folder, source=source)
    b = user_plants.BOUNDS
    path, _ = write(fmu, sigma="x", u="F", r=b["r"], C=b["C"], Km=b["Km"], KM=b["KM"],
                    metrics=["x", "v"], stop=1.0, out=folder / "crash.toml")
    return path
