"""Functions the isolation tests run in child processes (tests/test_isolation.py)."""
import os
import signal
import time


def double(x):
    print("a line of the child's own")
    return 2 * x


def segfault():
    os.kill(os.getpid(), signal.SIGSEGV)


def abort_after_result():
    """Return normally; the interpreter then dies at exit (as pythonfmu's exit path can)."""
    import atexit
    atexit.register(os.abort)
    return "written"


def raises():
    raise KeyError("no such key")


def sleeps():
    time.sleep(60)
