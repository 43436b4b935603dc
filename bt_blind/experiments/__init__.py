"""The paper's experiments as campaigns: run specs, executors, a resumable results store, a report.

``bt-blind experiment NAME`` expands a named campaign (:mod:`.campaigns`) into
run specs with deterministic seeds (:mod:`.seeds`), runs those not yet in the
output directory on a local process pool or a Dask cluster (:mod:`.executors`,
:mod:`.runone`), appending one flushed JSON line per run (:mod:`.store`,
:mod:`.driver`); ``bt-blind report DIR`` turns the results into a markdown
report beside the paper's numbers, with plots (:mod:`.report`).
"""

from bt_blind.experiments.campaigns import Campaign, Placement, RunSpec
from bt_blind.experiments.driver import CampaignSummary, run_campaign
from bt_blind.experiments.seeds import run_seed
from bt_blind.experiments.shipped import CAMPAIGNS, get_campaign
from bt_blind.experiments.store import ResultStore, read_results

__all__ = [
    "CAMPAIGNS",
    "Campaign",
    "Placement",
    "RunSpec",
    "get_campaign",
    "CampaignSummary",
    "run_campaign",
    "run_seed",
    "ResultStore",
    "read_results",
]
