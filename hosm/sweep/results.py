"""The results file of a sweep, ``results.jsonl``, and the rows read back from it on demand
(see :mod:`hosm.sweep`).

The client holds no row in memory: it appends each row as it comes and keeps, per point, the
place of its row in the file (:class:`Rows`: an offset and a flag per point id), not the
row's fields.
"""
import json
import os
from collections.abc import Mapping
from pathlib import Path


from .plan import SweepError


# --- the results file --------------------------------------------------------------------

class ResultsFile:
    """``results.jsonl``, appended by the client only, one line per finished run; the rows
    of one batch are fsync-ed together (:meth:`sync`).

    Parameters
    ----------
    path : str or Path
        The ``results.jsonl`` file.
    """

    def __init__(self, path):
        self.path = Path(path)
        self._f = None

    def scan(self):
        """(offset, row) of every line that parses, in file order; a line that does not (a
        write cut short) is skipped."""
        if not self.path.is_file():
            return
        with open(self.path, "rb") as f:
            offset = 0
            for line in f:
                try:
                    row = json.loads(line)
                    row["id"]
                except (ValueError, KeyError, TypeError):
                    row = None
                if row is not None:
                    yield offset, row
                offset += len(line)

    def read(self):
        """{id: row}: an id's ok row if it has one, else its last row (every row in memory:
        for small files; :meth:`index` for any size)."""
        rows = {}
        for _, row in self.scan():
            if rows.get(row["id"], {}).get("status") != "ok":
                rows[row["id"]] = row
        return rows

    def index(self, ids):
        """The ok rows of the points ``ids`` already in the file, as :class:`Rows`, and how
        many rows (of any point and status) the file holds.

        Parameters
        ----------
        ids : container of str
            The point ids of interest.
        """
        rows, count = Rows(self.path), 0
        for offset, row in self.scan():
            count += 1
            if row["id"] in ids and row.get("status") == "ok":
                rows.keep(row["id"], offset, True)
        return rows, count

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
        """Append one result row as a JSON line (flushed to the system, not yet fsync-ed);
        return the line's offset.

        Parameters
        ----------
        row : dict
            The result row.
        """
        self._f.seek(0, os.SEEK_END)
        offset = self._f.tell()
        self._f.write((json.dumps(row) + "\n").encode("utf-8"))
        self._f.flush()
        return offset

    def sync(self):
        """fsync what was appended: on disk even if the machine stops."""
        if self._f is not None:
            os.fsync(self._f.fileno())

    def close(self):
        """fsync and close the file (once)."""
        if self._f is not None:
            self.sync()
            self._f.close()
            self._f = None


class Rows(Mapping):
    """Point id -> its row in a results file, read from the file when asked for.

    Holds each id's offset in the file and whether that row is ok; :meth:`keep` follows the
    sweep's rule: an ok row replaces what an id had, a failed row is kept only for an id
    without a row.

    Parameters
    ----------
    path : str or Path
        The ``results.jsonl`` file.
    """

    def __init__(self, path):
        self.path = Path(path)
        self._at = {}        # id -> (offset, ok)
        self._f = None

    def keep(self, pid, offset, ok):
        """Note the row of ``pid`` at ``offset`` (ok or not) by the rule above.

        Parameters
        ----------
        pid : str
            The point id.
        offset : int
            Where its line starts in the file.
        ok : bool
            Whether its status is ok.
        """
        if ok or pid not in self._at:
            self._at[pid] = (offset, bool(ok))

    def is_ok(self, pid):
        """Whether ``pid`` has an ok row.

        Parameters
        ----------
        pid : str
            The point id.
        """
        return self._at.get(pid, (0, False))[1]

    def __getitem__(self, pid):
        offset, _ = self._at[pid]
        if self._f is None:
            self._f = open(self.path, "rb")
        self._f.seek(offset)
        return json.loads(self._f.readline())

    def __iter__(self):
        return iter(self._at)

    def __len__(self):
        return len(self._at)

    def __contains__(self, pid):
        return pid in self._at

    def close(self):
        """Close the file read from (it is opened again when a row is asked for)."""
        if self._f is not None:
            self._f.close()
            self._f = None

    def __del__(self):
        self.close()
