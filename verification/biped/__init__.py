"""Analyses of the multibody biped and its benchmark (``cpwalk biped``), split by subject.

==========================================  ===============================================
:mod:`verification.biped.common`            benchmark controllers, robot masses
:mod:`verification.biped.identification`    ZMP-lag fit (eq. 24) and the Sec. IV analysis
:mod:`verification.biped.prediction`        the LIP's prediction of a biped run
:mod:`verification.biped.landing`           landing errors, end-of-walk summary
:mod:`verification.biped.impact`            swing-leg impact statistics, ZMP at the edge
:mod:`verification.biped.push`              push-recovery search and push response
:mod:`verification.biped.render`            GIF / key frames of a walk
:mod:`verification.biped.results`           :class:`BipedBenchResult` (the runner's result)
:mod:`verification.biped.bench`             :func:`run_biped_bench` (the runner)
:mod:`verification.biped.report`            findings and ``report.md`` (a writer)
:mod:`verification.biped.figures`           the figures (a writer)
==========================================  ===============================================

Runners return result objects; writers import results, never the reverse.
"""
