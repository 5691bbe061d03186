"""``python -m tests.fuzz [--all] [--fmus DIR]``: see :mod:`tests.fuzz.runner`."""

import sys

from tests.fuzz.runner import main

sys.exit(main())
