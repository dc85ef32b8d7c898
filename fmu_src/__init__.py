"""The FMU sources: one folder per model (``interface.csv``, the pythonfmu script, a README with
the equations, a reference result), plus the shared pythonfmu adapter and its loader.

Installed with the package so that ``hosm build`` works from a wheel; nothing here is imported
by the numerical core.
"""
