"""The results file of a sweep, ``results.jsonl`` (see :mod:`hosm.sweep`)."""
import json
import os
from pathlib import Path


from .plan import SweepError


# --- the results file --------------------------------------------------------------------

class ResultsFile:
    """``results.jsonl``, appended by the client only, one fsync-ed line per finished run.

    Parameters
    ----------
    path : str or Path
        The ``results.jsonl`` file.
    """

    def __init__(self, path):
        self.path = Path(path)
        self._f = None

    def read(self):
        """{id: row}: an id's ok row if it has one, else its last row. Lines that do not
        parse (a write cut short) are skipped."""
        rows = {}
        if not self.path.is_file():
            return rows
        with open(self.path, encoding="utf-8") as f:
            for line in f:
                try:
                    row = json.loads(line)
                    pid = row["id"]
                except (ValueError, KeyError, TypeError):
                    continue
                if rows.get(pid, {}).get("status") != "ok":
                    rows[pid] = row
        return rows

    def open(self):
        """Open the file for appending, under an exclusive lock (one writer per results file)."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "a+b")
        try:
            import fcntl
            fcntl.flock(self._f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except ImportError:
            pass
        except OSError:
            self._f.close()
            self._f = None
            raise SweepError(f"{self.path} is being written by another sweep: wait for it, "
                             "or choose another --out") from None
        self._f.seek(0, os.SEEK_END)
        if self._f.tell() > 0:
            self._f.seek(-1, os.SEEK_END)
            if self._f.read(1) != b"\n":       # a line cut short: start on a fresh one
                self._f.write(b"\n")
        return self

    def append(self, row):
        """Append one result row as a JSON line, flushed and fsync-ed.

        Parameters
        ----------
        row : dict
            The result row.
        """
        self._f.write((json.dumps(row) + "\n").encode("utf-8"))
        self._f.flush()
        os.fsync(self._f.fileno())

    def close(self):
        """Close the file (once)."""
        if self._f is not None:
            self._f.close()
            self._f = None
