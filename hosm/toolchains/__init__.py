"""The project's FMUs in tools we did not write.

- :mod:`~hosm.toolchains.common`: the errors, the time conventions, the optional import, the
  checked system (:class:`~hosm.toolchains.common.FmuSystem`) every master is given and the
  :class:`~hosm.toolchains.common.Master` record;
- one module per master: :mod:`~hosm.toolchains.hosm_master` (ours, the reference),
  :mod:`~hosm.toolchains.libcosim`, :mod:`~hosm.toolchains.ecos` (Python API and command-line
  tool) and :mod:`~hosm.toolchains.fmpy_ssp`;
- :mod:`~hosm.toolchains.registry`: the masters by name, and ``run_system``;
- :mod:`~hosm.toolchains.ssp`: SSP 1.0 files, the build's ``Car3.ssp`` and ``hosm ssp``;
- :mod:`~hosm.toolchains.crosscheck`: the FMI cross-check package and ``hosm crosscheck``;
- :mod:`~hosm.toolchains.compare`: each master's run of a scenario against ours, replayed
  with the master's own time arithmetic.
"""
