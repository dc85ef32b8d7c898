"""``python -m hosm.cmaster``: car3 and the floor under the C master (:func:`hosm.cmaster.main`)."""
import sys

from . import main

sys.exit(main())
