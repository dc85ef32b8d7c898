"""The old name of :mod:`hosm.tuning` (``hosm tune``), which was a study here: the same
module object, so that ``from hosm.studies.tuning import suggest`` and
``python -m hosm.studies.tuning`` keep working."""
import sys

from .. import tuning as _tuning

if __name__ == "__main__":
    sys.exit(_tuning.main())
sys.modules[__name__] = _tuning
