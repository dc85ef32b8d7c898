"""What several test modules share, so that no test module imports another: case tables
(:mod:`~helpers.fmu_cases`, :mod:`~helpers.native_cases`, :mod:`~helpers.fmu_misuse`), ways
to run an FMU or a slave class (:mod:`~helpers.fmu_run`, :mod:`~helpers.slaves`,
:mod:`~helpers.harness`), the C hosts for other platforms (:mod:`~helpers.cross`), the user
plants (:mod:`~helpers.user_plants`), and the targets of child processes and Dask workers
(:mod:`~helpers.isolation_targets`, :mod:`~helpers.sweep_faults`). ``tests/`` is on the path
through pyproject's ``pythonpath``, and a child process inherits it (:mod:`hosm.isolation`).
"""
