"""Robustness campaigns: Monte Carlo co-simulation on Dask distributed (``cpwalk campaign``).

Modules, one subject each: :mod:`~verification.campaign.spec` (the TOML spec and its
validation), :mod:`~verification.campaign.sampling` (the values of sample ``i``),
:mod:`~verification.campaign.tasks` (what a worker runs), :mod:`~verification.campaign.results`
(checkpointed Parquet chunks, ``results.parquet``), :mod:`~verification.campaign.runner`
(the Dask client, fault handling, ``--resume``) and :mod:`~verification.campaign.report`
(``report.md`` and figures).
"""

from verification.campaign.report import findings, wilson_interval, write_report
from verification.campaign.runner import CampaignEnvironmentError, CampaignRun, run_campaign
from verification.campaign.sampling import sample_values
from verification.campaign.spec import CampaignSpec, load_spec, parse_spec
from verification.campaign.tasks import run_sample

__all__ = [
    "CampaignEnvironmentError",
    "CampaignRun",
    "CampaignSpec",
    "findings",
    "load_spec",
    "parse_spec",
    "run_campaign",
    "run_sample",
    "sample_values",
    "wilson_interval",
    "write_report",
]
