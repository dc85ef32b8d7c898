"""Progress on stderr: a tqdm bar on a terminal, plain lines in a log.

A bar redraws itself many times a second; written to a file or a pipe every redraw is a line
(a 100 KB log for one ``hosm reproduce``). So the bar is shown only when stderr is a terminal;
otherwise :class:`Progress` writes one plain line when it starts and, with ``lines = N``, one
at each N-th of the way and at the end. ``quiet`` writes nothing.
"""
import sys


def is_terminal(stream=None):
    """Whether ``stream`` (default stderr) is a terminal.

    Parameters
    ----------
    stream : file, optional
        The stream.
    """
    stream = sys.stderr if stream is None else stream
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


def plural(n, word, words=None):
    """``1 step``, ``2 steps``, ``0 points``.

    Parameters
    ----------
    n : int
        The count.
    word : str
        The singular.
    words : str, optional
        The plural, when not ``word + "s"``.
    """
    return f"{n} {word if n == 1 else (words or word + 's')}"


def every(k, word="step"):
    """``every step`` (k = 1), ``every 2 steps``, ``every 30 steps``.

    Parameters
    ----------
    k : int
        The spacing.
    word : str
        The unit.
    """
    return f"every {word}" if k == 1 else f"every {plural(k, word)}"


class Progress:
    """Progress over ``total`` units (steps, runs).

    Parameters
    ----------
    total : int
    desc : str
        What runs ("car3 tau=1e-3", "sweep chain4").
    unit : str
        The unit, singular ("step", "run").
    quiet : bool
        Write nothing.
    lines : int
        Without a terminal: plain lines at every ``1/lines`` of the way (0: the start line
        only).
    initial : int
        Units already done (a resumed sweep).
    stream : file, optional
        Where to write (default stderr).
    """

    def __init__(self, total, desc, unit="step", quiet=False, lines=0, initial=0, stream=None):
        self.total, self.desc, self.unit = int(total), desc, unit
        self.done = int(initial)
        self.stream = sys.stderr if stream is None else stream
        self.bar = None
        self.lines = lines
        self._next = 1
        self.quiet = quiet
        if quiet:
            return
        if is_terminal(self.stream):
            from tqdm import tqdm
            self.bar = tqdm(total=self.total, initial=self.done, desc=desc, unit=unit,
                            unit_scale=unit == "step", leave=False, file=self.stream,
                            mininterval=0.5, dynamic_ncols=True)
        else:
            self._say(f"{desc}: {plural(self.total, unit)}"
                      + (f", {self.done} done already" if self.done else "") + " ...")

    def _say(self, line):
        print(line, file=self.stream, flush=True)

    def set(self, done):
        """The units done so far (the master's ``progress(steps_done)``).

        Parameters
        ----------
        done : int
            Units done.
        """
        self.update(done - self.done)

    def update(self, n=1):
        """``n`` more units done.

        Parameters
        ----------
        n : int
            Units.
        """
        self.done += n
        if self.quiet:
            return
        if self.bar is not None:
            self.bar.update(n)
        elif self.lines and self.total:
            crossed = False   # one line however many marks this update passed
            while self._next <= self.lines and self.done * self.lines >= self._next * self.total:
                self._next += 1
                crossed = True
            if crossed:
                self._say(f"{self.desc}: {self.done}/{self.total} {self.unit}s")

    def close(self):
        """End the bar (nothing to do for plain lines)."""
        if self.bar is not None:
            self.bar.close()
            self.bar = None


#: long work says where it is at least this often [s] (``hosm reproduce``'s rows)
HEARTBEAT = 15.0


class Heartbeat:
    """A clock for status lines while long work runs: :meth:`due` is true at most once per
    ``seconds``.

    Parameters
    ----------
    seconds : float
        The least time between two status lines.
    clock : callable, optional
        The clock [s] (default :func:`time.monotonic`).
    """

    def __init__(self, seconds=HEARTBEAT, clock=None):
        import time
        self.seconds, self._clock = float(seconds), clock or time.monotonic
        self.t0 = self._clock()
        self._next = self.t0 + self.seconds

    @property
    def elapsed(self):
        """Seconds since the start."""
        return self._clock() - self.t0

    def due(self):
        """Whether a status line is due now (and, if so, the next one ``seconds`` later)."""
        now = self._clock()
        if now < self._next:
            return False
        self._next = now + self.seconds
        return True
