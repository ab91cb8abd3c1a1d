"""Campaigns: generated scenes × methods × seeds × parameters, run locally or on a Dask
cluster, one SQLite row per run (resumable), and comparison reports.

>>> from gyroavoid.campaign import load_campaign, run_campaign
>>> spec = load_campaign("gyro-vs-apf-vs-cbf-quadrotor")      # built-in name or .toml path
>>> run_campaign(spec, "results.sqlite", workers=2)
"""
from .executors import CampaignSummary, run_campaign
from .runner import STATUSES, execute_run
from .spec import CampaignSpec, RunSpec, builtin_campaigns, load_campaign, loads_campaign, method_available
from .storage import COLUMNS, open_db, read_rows

__all__ = ["CampaignSpec", "RunSpec", "builtin_campaigns", "load_campaign", "loads_campaign", "method_available",
           "STATUSES", "execute_run", "COLUMNS", "open_db", "read_rows", "CampaignSummary", "run_campaign"]
