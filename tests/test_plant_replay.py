"""Replaying the bridge inputs: the plant's own error, and the continuous cross-check."""
from __future__ import annotations

from concurrent.futures import Executor, Future, ThreadPoolExecutor

import numpy as np

from hil_stubs.reports.plant_replay import REFERENCE, compare, record, replay, replay_continuous
from firmware_model.plant import Fidelity, Plant
from firmware_model.scenes.sweep import Sweeper, SweepError

import pytest


def test_replaying_a_runs_inputs_reproduces_it_bit_for_bit():
    inputs, result = record("step-depth", Fidelity())
    own, plant = replay("step-depth", inputs, Fidelity())
    assert len(inputs) == result.cycles
    # the trace samples every 10th cycle, from READY on
    start = len(inputs) - 10 * len(result.trace.dx)
    np.testing.assert_array_equal(own.dx[start + 9::10], np.asarray(result.trace.dx))
    np.testing.assert_array_equal(own.tension[start + 9::10], np.asarray(result.trace.tension))


def test_reference_agrees_with_radau_and_the_default_is_close():
    inputs, result = record("step-depth", Fidelity())
    start = round((result.metrics["homing_time_s"] + 0.2) * 10_000)
    ref, _ = replay("step-depth", inputs, REFERENCE, start, start + 120)
    own, _ = replay("step-depth", inputs, Fidelity(), start, start + 120)
    radau, per_cycle, evals = replay_continuous("step-depth", inputs, start, start + 120)
    assert compare(ref, radau)["pull_error_m"] < 1e-7 and per_cycle > 0 and evals > 1
    err = compare(own, ref)
    assert 0.0 < err["pull_error_m"] < 1e-6 and err["tension_error_N"] < 1e-3
    assert ref.dx[-1] > ref.dx[0]  # the window has motion in it


def test_a_string_drawn_taut_mid_step_takes_tension_within_that_step():
    """The onset is resolved inside the step: a 1-substep plant and a 100-substep one agree
    on the tension of the cycle in which the string goes taut."""
    plants = [Plant(fidelity=Fidelity(substeps=n), string_offset=-2e-6) for n in (1, 100)]
    taut_at = []
    for plant in plants:
        for k in range(400):
            plant.step(0.5, True)
            if plant.state.tension > 0.0:
                taut_at.append((k, plant.state.tension))
                break
    (k1, t1), (k100, t100) = taut_at
    assert k1 == k100 and abs(t1 - t100) < 0.1 * t100


def test_sweep_gives_the_same_results_on_one_worker_and_two():
    sets = [{"seed": 1, "depth_kp": 500.0}, {"seed": 2, "depth_kp": 700.0}]
    with Sweeper(1) as one, Sweeper(2) as two:
        a = [r.metrics for r in one.run("step-depth", sets)]
        b = [r.metrics for r in two.run("step-depth", sets)]
    assert a == b and a[0] != a[1]


class _SubmitOnly(Executor):
    """An executor with only the abstract interface (as a cluster's may be): ``submit``
    runs the job at once, here, and counts it."""

    def __init__(self):
        self.submitted = 0

    def submit(self, fn, /, *args, **kwargs):
        self.submitted += 1
        future = Future()
        future.set_result(fn(*args, **kwargs))
        return future


def test_sweep_runs_on_any_executor_with_the_same_results():
    sets = [{"seed": 1, "depth_kp": 500.0}, {"seed": 2, "depth_kp": 700.0}]
    with Sweeper(1) as one:
        reference = [r.metrics for r in one.run("step-depth", sets)]
    custom = _SubmitOnly()
    with ThreadPoolExecutor(2) as threads:
        with Sweeper(executor=threads) as on_threads, Sweeper(executor=custom) as on_custom:
            assert [r.metrics for r in on_threads.run("step-depth", sets)] == reference
            assert [r.metrics for r in on_custom.run("step-depth", sets)] == reference
        assert threads.submit(abs, -1).result() == 1  # the caller's executor stays open
    assert custom.submitted == len(sets)


def test_sweep_runs_on_a_dask_cluster_with_one_workers_results():
    """The executor a sweep that outgrows this machine would take: dask.distributed's
    (two worker processes here; a cluster's scheduler address works the same way)."""
    import distributed  # (the test extra has it)
    sets = [{"seed": 1, "depth_kp": 500.0}, {"seed": 2, "depth_kp": 700.0},
            {"seed": 3, "depth_kp": 900.0}]
    with Sweeper(1) as one:
        reference = [r.metrics for r in one.run("step-depth", sets)]
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as client, \
            Sweeper(executor=client.get_executor()) as on_dask:
        results = on_dask.run("step-depth", sets)
        assert len(client.scheduler_info()["workers"]) == 2
    assert [r.metrics for r in results] == reference


def test_sweep_refuses_what_cannot_run():
    with pytest.raises(SweepError):
        Sweeper(0)
    with pytest.raises(SweepError, match="Executor"):
        Sweeper(executor=object())
    with Sweeper(1) as sw, pytest.raises(SweepError):
        sw.run("no-such-scene", [{}])


def test_food_touched_within_a_step_gets_its_stiffness_in_that_step():
    """The food's contact is a kink in the load: the step that crosses it is re-linearised
    where it lands, so one substep and a hundred agree on the tension of that cycle."""
    from firmware_model.plant import FOODS

    def contact(substeps):
        plant = Plant(fidelity=Fidelity(substeps=substeps), food=FOODS["almond"])
        for k in range(20000):
            plant.step(0.12, True)
            if plant.state.squeeze > 0.0:
                return k, plant.state.tension
    (k1, t1), (k100, t100) = contact(1), contact(100)
    assert k1 == k100 and abs(t1 - t100) < 6e-3  # 12.7 mN without the re-linearisation
