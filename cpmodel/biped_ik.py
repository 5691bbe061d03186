"""Deprecated alias of :mod:`cpmodel.biped.ik` (removed in the next release)."""

import warnings

from cpmodel.biped.ik import *  # noqa: F403
from cpmodel.biped.ik import __all__  # noqa: F401

warnings.warn(
    "cpmodel.biped_ik is deprecated; import cpmodel.biped.ik instead",
    DeprecationWarning,
    stacklevel=2,
)
