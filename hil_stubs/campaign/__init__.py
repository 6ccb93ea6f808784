"""The truth campaign: the random sequences, the move matrix and feeding sessions as
independent, seeded jobs, run on any :class:`concurrent.futures.Executor` (a pool of this
machine's cores, or a dask.distributed cluster's), each job's result kept in a resumable
file as it lands.

* :mod:`.jobs`: what a job is, how each kind runs, and the campaigns the reports run;
* :mod:`.ledger`: the results file (one JSON line a job; a torn last line is dropped, a job
  counted once);
* :mod:`.engine`: submitting the jobs not yet in the file, re-running a job lost with its
  worker, progress;
* :mod:`.summary`: the counts and margins of a campaign's results, the same whatever ran
  them.
"""
from .engine import CampaignError, CampaignInterrupted, run_campaign, run_on_scheduler
from .jobs import Job, campaign_jobs, matrix_jobs, sequence_jobs, session_jobs
from .ledger import Ledger
from .summary import summarize

__all__ = ["CampaignError", "CampaignInterrupted", "Job", "Ledger", "campaign_jobs",
           "matrix_jobs", "run_campaign", "run_on_scheduler", "sequence_jobs",
           "session_jobs", "summarize"]
