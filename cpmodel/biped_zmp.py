"""Deprecated alias of :mod:`cpmodel.biped.zmp` (removed in the next release)."""

import warnings

from cpmodel.biped.zmp import *  # noqa: F403
from cpmodel.biped.zmp import __all__  # noqa: F401

warnings.warn(
    "cpmodel.biped_zmp is deprecated; import cpmodel.biped.zmp instead",
    DeprecationWarning,
    stacklevel=2,
)
