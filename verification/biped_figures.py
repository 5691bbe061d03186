"""Deprecated alias of :mod:`verification.biped.figures` (removed in the next release)."""

import warnings

from verification.biped.figures import *  # noqa: F403
from verification.biped.figures import __all__  # noqa: F401

warnings.warn(
    "verification.biped_figures is deprecated; import verification.biped.figures instead",
    DeprecationWarning,
    stacklevel=2,
)
