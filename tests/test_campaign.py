"""The truth campaign on any executor: a dask cluster's, a results file that resumes, a job
lost with its worker run again and counted once, the same counts and margins as at home."""
from __future__ import annotations

import json
import os
import signal
import threading
from concurrent.futures import BrokenExecutor, Executor, Future, ThreadPoolExecutor

import pytest

from hil_stubs.campaign import (CampaignError, CampaignInterrupted, Job, Ledger, run_campaign,
                                sequence_jobs, session_jobs, summarize)
from hil_stubs.campaign import engine
from hil_stubs.campaign.jobs import JobError, execute
from hil_stubs.campaign.ledger import LedgerError

#: a small campaign of every kind: two feeding sessions, a batch of two truth sequences,
#: one move-matrix run
JOBS = [*session_jobs(2, bites=3, seed=5), *sequence_jobs(2, batch=2, seed=77),
        Job("matrix", ("reduced", None, None, 2, "C"))]


@pytest.fixture(scope="module")
def at_home() -> dict:
    """The campaign run in this process: the reference every other run must equal."""
    return summarize(JOBS, run_campaign(JOBS, workers=1, progress=False))


class Counting(Executor):
    """Runs each job in a thread, counting what it was given; the first ``fail`` futures
    fail as a lost worker's do (``lost``), or as a broken pool's."""

    def __init__(self, fail: int = 0, lost: type[BaseException] = RuntimeError):
        self.pool = ThreadPoolExecutor(1)
        self.submitted: list[Job] = []
        self.fail, self.lost = fail, lost

    def submit(self, fn, /, *args, **kwargs) -> Future:
        self.submitted.append(args[0])
        if len(self.submitted) <= self.fail:
            future: Future = Future()
            future.set_exception(self.lost("worker lost"))
            return future
        return self.pool.submit(fn, *args, **kwargs)


def test_each_part_counts_what_its_jobs_ran(at_home):
    """The sessions, the sequences and the matrix are each summed from their own jobs."""
    fed = at_home["feeding_sessions"]
    assert fed["sessions"] == 2 and fed["bites"] == 6 and fed["clean"], fed
    assert 3 * 6 <= fed["moves"] <= 4 * 6  # open, [scoop depth], close, open a bite
    seqs = at_home["truth_sequences_reduced"]
    assert seqs["sequences"] == 2 and seqs["seeds"] == [77] and seqs["clean"], seqs
    assert at_home["move_matrix"]["moves"] == 6 and at_home["move_matrix"]["sheets"] == ["C"]
    assert any(row["debounced"] > 0 for row in fed["margins"].values())


def test_a_results_file_resumes_where_it_stood(tmp_path, at_home):
    """Stopped with one job's line torn mid-write, a rerun runs that job alone, and the
    summary is the whole campaign's."""
    path = tmp_path / "campaign.jsonl"
    run_campaign(JOBS, results=path, workers=1, progress=False)
    lines = path.read_text().splitlines(keepends=True)
    assert len(lines) == 1 + len(JOBS) and json.loads(lines[0])["jobs"] == len(JOBS)
    path.write_text("".join(lines[:-1]) + lines[-1][:25])  # (the last job's line, torn)
    executor = Counting()
    results = run_campaign(JOBS, executor=executor, results=path, progress=False)
    last = json.loads(lines[-1])["job"]
    assert [job.id for job in executor.submitted] == [last]
    assert summarize(JOBS, results) == at_home
    assert len(path.read_text().splitlines()) == 1 + len(JOBS)  # (the torn line is gone)


def test_a_job_that_lands_twice_counts_once(tmp_path):
    path = tmp_path / "twice.jsonl"
    ledger = Ledger(path, JOBS)
    assert ledger.record(JOBS[0], {"moves": 3}) and not ledger.record(JOBS[0], {"moves": 9})
    with open(path, "a") as f:  # (a worker thought lost that finished after all)
        f.write(json.dumps({"job": JOBS[0].id, "result": {"moves": 9}}) + "\n")
    again = Ledger(path, JOBS)
    assert len(again) == 1 and again[JOBS[0]] == {"moves": 3}


def test_a_results_file_of_another_campaign_is_refused(tmp_path):
    path = tmp_path / "other.jsonl"
    Ledger(path, JOBS[:2])
    with pytest.raises(LedgerError, match="another campaign"):
        Ledger(path, JOBS)
    path.write_text('{"not": "a campaign"}\n')
    with pytest.raises(LedgerError, match="not a campaign"):
        Ledger(path, JOBS)


def test_a_job_lost_with_its_worker_runs_again_and_counts_once(at_home):
    """A failed future (dask's ``KilledWorker`` once its scheduler gives up) is submitted
    again; past ``retries`` the campaign stops by name."""
    executor = Counting(fail=2)
    results = run_campaign(JOBS, executor=executor, progress=False)
    assert len(executor.submitted) == len(JOBS) + 2
    assert summarize(JOBS, results) == at_home
    with pytest.raises(CampaignError, match="failed 3 times"):
        run_campaign(JOBS[:1], executor=Counting(fail=3), progress=False, retries=2)


def test_a_broken_local_pool_is_replaced_and_its_jobs_rerun(monkeypatch, tmp_path, at_home):
    """A pool a dead worker breaks fails every future it holds (``BrokenProcessPool``): the
    campaign goes on on a new pool, which runs what had not landed."""
    pools: list[Counting] = []

    def pool(workers, mp_context):
        pools.append(Counting(fail=1 if not pools else 0, lost=BrokenExecutor))
        return pools[-1]
    monkeypatch.setattr(engine, "ProcessPoolExecutor", pool)
    results = run_campaign(JOBS, results=tmp_path / "r.jsonl", workers=2, progress=False)
    assert len(pools) == 2 and len(pools[1].submitted) >= 1
    assert summarize(JOBS, results) == at_home
    with pytest.raises(CampaignInterrupted):  # (a caller's executor is the caller's to mend)
        run_campaign(JOBS[:1], executor=Counting(fail=1, lost=BrokenExecutor), progress=False)


def test_jobs_are_named_by_their_kind():
    with pytest.raises(JobError, match="kind"):
        Job("soak", ())
    assert Job("session", (1, 2, "reduced")).id == 'session[1, 2, "reduced"]'
    assert execute(Job("session", (3, 1, "reduced")))["bites"] == 1


def test_the_campaign_on_a_dask_cluster_equals_the_local_run_with_a_worker_killed(at_home):
    """Two worker processes of a LocalCluster; once a job is running, its worker is killed.
    The scheduler runs the lost job again on the other, and every job counts once: the
    same counts and margins as the run at home."""
    import distributed  # (the test extra has it)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as client:
        killed: list[int] = []

        def kill_a_busy_worker() -> None:
            while not killed and not done.wait(0.01):  # (polling the cluster, not the model)
                busy = [addr for addr, keys in client.processing().items() if keys]
                for nanny in cluster.workers.values():
                    if busy and nanny.worker_address == busy[0] and nanny.pid:
                        os.kill(nanny.pid, signal.SIGKILL)
                        killed.append(nanny.pid)
                        return
        done = threading.Event()
        killer = threading.Thread(target=kill_a_busy_worker, daemon=True)
        killer.start()
        results = run_campaign(JOBS, executor=client.get_executor(pure=False),
                               progress=False)
        done.set()
        killer.join(timeout=5)
    assert killed, "no worker was killed"
    assert summarize(JOBS, results) == at_home


def test_no_scheduler_is_named():
    from hil_stubs.campaign import run_on_scheduler
    with pytest.raises(CampaignError, match="no dask scheduler"):
        run_on_scheduler(JOBS[:1], "tcp://127.0.0.1:9", progress=False, connect_timeout=1.0)


def test_the_command_line_sends_the_campaign_to_a_scheduler_and_resumes(tmp_path, capsys):
    """``kirispoon report campaign --scheduler ADDRESS --results FILE``: the jobs go to the
    cluster, the file keeps them, and the same command again runs nothing and prints the
    same counts."""
    import distributed
    from host_driver.cli import main
    path = tmp_path / "campaign.jsonl"
    args = ["report", "campaign", "--sequences", "2", "--sessions", "1", "--bites", "2",
            "--seed", "3", "--results", str(path), "--json"]
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=True,
                                  dashboard_address=":0") as cluster:
        assert main([*args, "--scheduler", cluster.scheduler_address]) == 0
    first = json.loads(capsys.readouterr().out)
    assert first["truth_sequences_reduced"]["sequences"] == 2
    assert first["feeding_sessions"]["bites"] == 2
    assert main(args) == 0  # (no scheduler now: nothing is left to run)
    assert json.loads(capsys.readouterr().out) == first
    assert main(["report", "campaign", "--sessions", "2", "--results", str(path)]) == 2
    assert "another campaign" in capsys.readouterr().err
    assert main(["report", "campaign", "--bites", "0"]) == 2
    assert "--bites >= 1" in capsys.readouterr().err
