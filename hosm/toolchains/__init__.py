"""The project's FMUs in tools we did not write.

- :mod:`~hosm.toolchains.masters`: the independent masters (libcosim, Ecos API and CLI), the SSP
  writer and the FMI cross-check tree, each behind one function;
- :mod:`~hosm.toolchains.compare`: each tool's run of a scenario against our master replayed
  with the tool's own time arithmetic (the time conventions), ``Car3.ssp`` and the
  ``hosm crosscheck`` / ``hosm ssp`` commands.
"""
