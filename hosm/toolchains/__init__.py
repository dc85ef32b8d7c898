"""The project's FMUs in tools we did not write.

- :mod:`~hosm.toolchains.masters`: the independent masters (libcosim, Ecos API and CLI), each
  behind one function;
- :mod:`~hosm.toolchains.ssp`: the SSP 1.0 writer;
- :mod:`~hosm.toolchains.crosscheck`: FMI cross-check trees and their validation;
- :mod:`~hosm.toolchains.compare`: each tool's run of a scenario against our master replayed
  with the tool's own time arithmetic (the time conventions), ``Car3.ssp`` and the handlers
  of ``hosm crosscheck`` / ``hosm ssp``.
"""
