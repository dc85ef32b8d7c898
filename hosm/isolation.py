"""One process-isolation helper: a function or a command in a fresh child Python process.

An FMU runs native code inside its host, and pythonfmu's or a C++ master's failure can kill
that host (SIGSEGV, SIGABRT). Whatever must survive such a crash runs its risky part here:
a sweep point (:func:`hosm.sweep.execute.run_point_process`), a row of ``hosm reproduce``
(:mod:`hosm.reproduce`), an Ecos run (:func:`hosm.toolchains.ecos.run_ecos`) and each
run of the misuse soak (``tests/helpers/fmu_misuse.py``). The crash then becomes an
:class:`Outcome` that names the signal (or the exit status, or the timeout), which the
caller turns into a failed row or one :class:`ChildFailed` exception.

- :func:`run_function` imports ``"module:function"`` in the child, calls it with pickled
  arguments and pickles back the value or the exception it raised;
- :func:`run_command` runs any command line (a script with its own arguments);
- :func:`call` is :func:`run_function` that returns the value, re-raises the function's own
  exception, and raises :class:`ChildFailed` for a crash or a timeout.

The child sees the caller's ``sys.path`` (``PYTHONPATH``) less the FMUs' ``resources/``
folders pythonfmu leaves there (:func:`importable_path`), so it imports the same modules,
and dies with its parent (``PR_SET_PDEATHSIG`` on Linux): a killed caller (a Dask worker)
leaves no orphan behind. One child per call, never reused: an FMU's process-wide state
(pythonfmu's script namespace, its interpreter guard) never leaks from one call to the next.
A timed-out child is killed (SIGKILL).
"""
import os
import pickle
import signal
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from hosm_core.errors import HosmError

_PARENT = "HOSM_ISOLATION_PARENT"
# the child imports this module by name (not as __main__), so that exceptions defined here
# pickle under their real module
_BOOT = "import sys; from hosm.isolation import _child; sys.exit(_child(sys.argv[1], sys.argv[2]))"


class ChildFailed(HosmError, RuntimeError):
    """A child process crashed, exited without a result, or timed out.

    Parameters
    ----------
    message : str
        One line: what, and how it ended.
    outcome : Outcome, optional
        The child's :class:`Outcome`.
    """

    def __init__(self, message, outcome=None):
        super().__init__(message)
        self.outcome = outcome


@dataclass
class Outcome:
    """What one child process did.

    Attributes
    ----------
    returncode : int or None
        The exit status; None when the child was killed for exceeding ``timeout``; negative
        when a signal ended it (``-11``: SIGSEGV).
    stdout, stderr : str
        What it printed.
    seconds : float
        Wall time [s].
    timeout : float or None
        The timeout it ran under [s].
    has_value, value, error
        The function's (:func:`run_function` only): whether it returned, its return value,
        or the exception it raised.
    """

    returncode: object
    stdout: str
    stderr: str
    seconds: float
    timeout: float = None
    has_value: bool = False
    value: object = None
    error: BaseException = None

    @property
    def timed_out(self):
        return self.returncode is None

    @property
    def crashed(self):
        """The process did not end normally: a signal, a non-zero exit or a timeout (for a
        function, also: no result written)."""
        return self.returncode != 0

    def how(self):
        """``killed by signal SIGSEGV``, ``exit status 3``, ``no result after 5 s``, ``exit
        status 0 without a result``."""
        rc = self.returncode
        if rc is None:
            return f"no result after {self.timeout:g} s, killed"
        if rc < 0:
            try:
                return f"killed by signal {signal.Signals(-rc).name}"
            except ValueError:
                return f"killed by signal {-rc}"
        return f"exit status {rc}"

    def tail(self, lines=2):
        """The last non-empty lines of stderr (the child's last words), joined by " / ".

        Parameters
        ----------
        lines : int
            How many.
        """
        out = [x.strip() for x in (self.stderr or "").splitlines() if x.strip()]
        return " / ".join(out[-lines:])


def _is_fmu_resources(entry):
    """Whether ``entry`` of ``sys.path`` is a pythonfmu FMU's extracted ``resources/``
    (it holds ``slavemodule.txt``)."""
    try:
        return (Path(entry) / "slavemodule.txt").is_file()
    except (OSError, ValueError):
        return False


def importable_path():
    """``sys.path`` without the FMUs' ``resources/`` folders: the path a child process gets.

    pythonfmu puts each FMU's ``resources/`` first on the host's ``sys.path`` when it
    instantiates the FMU, and leaves it there. Each holds a bundled ``hosm_core`` and its own
    model folder, so a child started with that path would import the first FMU's copy (one
    model only) in place of the installed package. The host itself is not affected: it
    imported ``hosm_core`` before any FMU.
    """
    return [p for p in sys.path if p and not _is_fmu_resources(p)]


@contextmanager
def clean_sys_path():
    """Within the block, ``sys.path`` is :func:`importable_path` (for code that starts
    processes from ``sys.path`` itself, as multiprocessing's spawn does for Dask's workers);
    restored after."""
    saved = list(sys.path)
    sys.path[:] = importable_path()
    try:
        yield
    finally:
        sys.path[:] = saved


def _environment(env):
    env = dict(os.environ if env is None else env)
    path = importable_path()
    if env.get("PYTHONPATH"):
        path.append(env["PYTHONPATH"])
    env["PYTHONPATH"] = os.pathsep.join(dict.fromkeys(path))
    env[_PARENT] = str(os.getpid())
    return env


def _text(x):
    if x is None:
        return ""
    return x.decode(errors="replace") if isinstance(x, bytes) else x


def run_command(argv, *, input=None, timeout=None, env=None, cwd=None):
    """Run ``argv`` in a child process; return its :class:`Outcome`.

    Parameters
    ----------
    argv : list
        The command line.
    input : str, optional
        Its stdin (default: /dev/null).
    timeout : float, optional
        Kill it after this long [s].
    env : dict, optional
        Its environment (default: this one); the caller's ``sys.path`` is added as
        ``PYTHONPATH``.
    cwd : str or Path, optional
        Its working folder.
    """
    t0 = time.perf_counter()
    try:
        p = subprocess.run([str(a) for a in argv], input=input, capture_output=True, text=True,
                           env=_environment(env), cwd=cwd, timeout=timeout,
                           stdin=None if input is not None else subprocess.DEVNULL)
    except subprocess.TimeoutExpired as exc:
        return Outcome(None, _text(exc.stdout), _text(exc.stderr), time.perf_counter() - t0,
                       timeout)
    return Outcome(p.returncode, p.stdout, p.stderr, time.perf_counter() - t0, timeout)


def run_function(target, args=(), kwargs=None, *, timeout=None, env=None, cwd=None):
    """Call a function in a fresh child process; return its :class:`Outcome` (``value`` or
    ``error`` when it finished).

    Arguments, value and exception travel pickled, through files (so the function may print
    anything). A non-zero exit after the value was written (a crash in the child's exit
    path) still counts as a crash: ``crashed`` is True, ``value`` is kept.

    Parameters
    ----------
    target : str
        ``"package.module:function"``, importable in the child.
    args : tuple
        Positional arguments (picklable).
    kwargs : dict, optional
        Keyword arguments (picklable).
    timeout, env, cwd
        As for :func:`run_command`.
    """
    module, _, name = target.partition(":")
    if not module or not name:
        raise ValueError(f"target = {target!r}: expected 'module:function'")
    with tempfile.TemporaryDirectory(prefix="hosm_child_") as tmp:
        job, out = Path(tmp) / "job.pkl", Path(tmp) / "out.pkl"
        job.write_bytes(pickle.dumps((module, name, tuple(args), dict(kwargs or {}))))
        outcome = run_command([sys.executable, "-c", _BOOT, str(job), str(out)],
                              timeout=timeout, env=env, cwd=cwd)
        if out.is_file():
            try:
                status, value = pickle.loads(out.read_bytes())
            except Exception as exc:  # a result that does not unpickle is the child's fault
                status, value = "error", RuntimeError(f"the child's result does not unpickle "
                                                      f"({type(exc).__name__}: {exc})")
            outcome.has_value = status == "ok"
            outcome.value = value if status == "ok" else None
            outcome.error = value if status == "error" else None
        elif outcome.returncode == 0:
            outcome.returncode = 1  # finished without a result: as good as a crash
    return outcome


def call(target, args=(), kwargs=None, *, timeout=None, what=None, env=None, cwd=None):
    """:func:`run_function`, then: the value; the function's own exception, re-raised; or
    :class:`ChildFailed` naming ``what``, the signal (or exit status, or timeout) and the
    child's last words on stderr.

    Parameters
    ----------
    target, args, kwargs, timeout, env, cwd
        As for :func:`run_function`.
    what : str, optional
        What ran, for the message (default: ``target``).
    """
    o = run_function(target, args, kwargs, timeout=timeout, env=env, cwd=cwd)
    if not o.crashed and o.error is not None:
        raise o.error
    if o.crashed:
        tail = o.tail()
        verb = "timed out" if o.timed_out else "crashed"
        raise ChildFailed(f"{what or target} {verb} ({o.how()})" + (f": {tail}" if tail else ""),
                          o)
    return o.value


def _die_with_parent():
    """Ask Linux to SIGKILL this process when the process that started it dies."""
    parent = int(os.environ.get(_PARENT, "0") or 0)
    if sys.platform.startswith("linux"):
        import ctypes
        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if parent and os.getppid() != parent:      # the parent died before prctl
        os._exit(1)


def _child(job, out):
    """The child's side of :func:`run_function`."""
    import importlib
    _die_with_parent()
    module, name, args, kwargs = pickle.loads(Path(job).read_bytes())
    try:
        outcome = ("ok", getattr(importlib.import_module(module), name)(*args, **kwargs))
    except BaseException as exc:  # the caller decides; SystemExit and all
        outcome = ("error", exc)
    try:
        data = pickle.dumps(outcome)
    except Exception as exc:
        data = pickle.dumps(("error", RuntimeError(f"{type(outcome[1]).__name__} from "
                                                   f"{module}:{name} does not pickle ({exc}): "
                                                   f"{outcome[1]!r}"[:2000])))
    Path(out).write_bytes(data)
    sys.stdout.flush()
    return 0
