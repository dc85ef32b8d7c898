"""Shared by the sweep tests: a fault to inject while a sweep runs."""
import os
import signal


class WorkerKiller:
    """``on_result`` callback of ``hosm.sweep.run_sweep`` that SIGKILLs the process of a worker
    with a point in flight, once, at the first result; ``killed`` then holds its ``pid`` and
    how many points it had ``in_flight``."""

    def __init__(self):
        self.killed = {}

    def __call__(self, row, client):
        if self.killed:
            return
        busy = [(addr, len(keys)) for addr, keys in client.processing().items() if keys]
        assert busy, "no point in flight when the first result came"
        addr, in_flight = busy[0]
        pid = client.run(os.getpid, workers=[addr])[addr]
        os.kill(pid, signal.SIGKILL)
        self.killed.update(pid=pid, in_flight=in_flight)
