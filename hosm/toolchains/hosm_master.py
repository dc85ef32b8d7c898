"""Our own master, :func:`hosm.master.cosimulate` on fmpy, in Jacobi order: the reference every
other master of :data:`hosm.toolchains.registry.MASTERS` is compared with."""
import numpy as np

from .common import Master

__all__ = ["run", "MASTER"]


def run(system, tau, stop, *, out_dir=None, ssp_path=None, env=None):
    """Run a checked system with :func:`hosm.master.cosimulate` in Jacobi order: the
    :class:`~hosm.toolchains.common.Master` entry (``out_dir``, ``ssp_path`` and ``env`` are
    not used).

    Returns
    -------
    dict of str to numpy.ndarray
        ``"time"`` (``k tau``, ``k = 0 .. n``) and ``"inst.var"`` of every record entry.
    """
    from ..master import cosimulate
    rows = cosimulate(system.fmus, list(system.connections), tau, stop,
                      start_values=system.start_values, ordering="jacobi",
                      order=list(system.order), record=list(system.record))
    return {name: np.asarray(rows[name]) for name in rows.dtype.names}


#: the registry's entry (:data:`hosm.toolchains.registry.MASTERS`)
MASTER = Master("hosm", "hosm", run, "hosm.master.cosimulate on fmpy (Jacobi)")
