"""Adversarial FMU fuzz suite (issue 13): see :mod:`tests.fuzz.runner`."""
