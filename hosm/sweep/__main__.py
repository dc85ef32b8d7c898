"""``python -m hosm.sweep --run-point``: the per-point entry of ``hosm sweep`` (a child
process of a Dask worker reads one job on stdin and prints its row)."""
import sys

from .execute import _point_main

if sys.argv[1:] == ["--run-point"]:
    sys.exit(_point_main())
print("python -m hosm.sweep is the per-point entry of `hosm sweep`; run `hosm sweep -h`",
      file=sys.stderr)
sys.exit(2)
