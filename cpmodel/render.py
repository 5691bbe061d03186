"""Deprecated alias of :mod:`cpmodel.biped.render` (removed in the next release)."""

import warnings

from cpmodel.biped.render import *  # noqa: F403
from cpmodel.biped.render import __all__  # noqa: F401

warnings.warn(
    "cpmodel.render is deprecated; import cpmodel.biped.render instead",
    DeprecationWarning,
    stacklevel=2,
)
