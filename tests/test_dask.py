"""Scale-out on a Dask cluster: the batch runner and the design sweep give the same numbers
on a LocalCluster (2 worker processes, 1 thread each) as in one or many local processes,
a failing variant is named, and a scheduler that cannot be used is a clear error."""

from __future__ import annotations

import json
import logging
import socket
import sys

import numpy as np
import pytest
from distributed import Client, LocalCluster

from nseca.cli import main
from nseca.executor import SchedulerError, VariantError, run_batch
from nseca.sim.batch import run_batch as sim_run_batch


@pytest.fixture(scope="module")
def cluster():
    """A LocalCluster of 2 processes × 1 thread on free ports, no dashboard, quiet, and a
    client connected to it."""
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=":0", worker_dashboard_address=None,
                      silence_logs=logging.ERROR) as lc, \
            Client(lc, set_as_default=False) as client:
        client.wait_for_workers(2, timeout=60)
        yield client


def _noisy(variant: float, seed: int) -> list[float]:
    """A variant's result that depends on its seed (a random draw) and its value."""
    rng = np.random.default_rng(seed)
    return [variant, *(variant + rng.standard_normal(3)).tolist()]


def _fail_on_two(variant: int, seed: int) -> int:
    if variant == 2:
        raise ValueError("two is not allowed")
    return variant


def test_cluster_gives_the_same_results_as_one_or_many_processes(cluster):
    variants = [0.5 * i for i in range(7)]
    one = run_batch(_noisy, variants, workers=1, seed=3, progress=False)
    two = run_batch(_noisy, variants, workers=2, seed=3, progress=False)
    on_client = run_batch(_noisy, variants, seed=3, progress=False, scheduler=cluster)
    address = cluster.scheduler.address
    on_address = sim_run_batch(_noisy, variants, seed=3, progress=False, scheduler=address)
    assert one == two == on_client == on_address
    assert [r[0] for r in one] == variants  # in input order
    assert one != run_batch(_noisy, variants, workers=1, seed=4, progress=False)
    # a client the caller passed stays open
    assert cluster.status == "running" and cluster.submit(abs, -1).result() == 1


def test_a_failing_variant_is_named_on_the_cluster(cluster):
    with pytest.raises(VariantError, match=r"variant 2 \(seed \d+\): ValueError: two is not"):
        run_batch(_fail_on_two, [0, 1, 2, 3], progress=False, scheduler=cluster)
    assert run_batch(_fail_on_two, [], scheduler=cluster) == []


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unreachable_scheduler_is_a_clear_error():
    address = f"tcp://127.0.0.1:{_free_port()}"
    with pytest.raises(SchedulerError, match=f"cannot reach the Dask scheduler at {address}"):
        run_batch(_noisy, [1.0], scheduler=address, connect_timeout=1.0, progress=False)


@pytest.mark.parametrize("address", ["notanaddress", "tcp://host-without-port", "tcp://a b:1"])
def test_a_malformed_address_is_named_before_connecting(address):
    with pytest.raises(SchedulerError, match="is not a Dask scheduler address"):
        run_batch(_noisy, [1.0], scheduler=address, progress=False)


def test_without_distributed_the_error_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails
    with pytest.raises(SchedulerError, match=r"tcp://h:1 .*pip install 'nseca\[dask\]'"):
        run_batch(_noisy, [1.0], scheduler="tcp://h:1", progress=False)


def _design_all(capsys, *extra: str) -> dict:
    code = main(["design", "--all", "--json", "--starts", "1", *extra])
    out, err = capsys.readouterr()
    assert code == 0, err
    return json.loads(out)


def test_design_sweep_gives_the_same_rows_on_the_cluster(cluster, capsys):
    local = _design_all(capsys)
    remote = _design_all(capsys, "--scheduler", cluster.scheduler.address)
    assert remote == local
    assert local["summary"]["designed"] >= 4


def test_design_library_on_a_client(cluster):
    from nseca.design import default_fit_range
    from nseca.design.batch import DESIGNED, design_rows
    from nseca.muscle import get_muscle

    muscles = {n: get_muscle(n) for n in ("BIClong", "BRA", "TRIlong")}
    local = design_rows(muscles, _design, default_fit_range, workers=2)
    remote = design_rows(muscles, _design, default_fit_range, scheduler=cluster)
    assert [r.to_dict() for r in remote] == [r.to_dict() for r in local]
    assert [r.status for r in local].count(DESIGNED) >= 2


def _design(muscle, fit_range):
    from nseca.design import optimize_design

    return optimize_design(muscle, fit_range, n_starts=1)


def test_scheduler_is_only_for_all(capsys):
    code = main(["design", "BIClong", "--scheduler", "tcp://127.0.0.1:1"])
    assert code == 2
    assert "--scheduler" in capsys.readouterr().err


def test_cli_reports_an_unreachable_scheduler(capsys, monkeypatch):
    monkeypatch.setattr("nseca.executor.CONNECT_TIMEOUT", 1.0)
    address = f"tcp://127.0.0.1:{_free_port()}"
    code = main(["design", "--all", "--json", "--starts", "1", "--scheduler", address])
    err = capsys.readouterr().err
    assert code == 2 and f"cannot reach the Dask scheduler at {address}" in err


def test_ensemble_gives_the_same_metrics_on_the_cluster(cluster):
    """Four plants of the step (each with its own identification): the same metrics, and
    the same per-plant numbers, in two local processes and on the cluster."""
    from nseca.sim.ensemble import run_ensemble

    local = run_ensemble("step", n=4, controller="paper", seed=2, workers=2, progress=False)
    remote = run_ensemble("step", n=4, controller="paper", seed=2, scheduler=cluster,
                          progress=False)
    # NaN (a paper step that never settles) compares unequal to itself: compare the JSON
    assert _json(remote.to_dict(members=True)) == _json(local.to_dict(members=True))
    assert len(set(local.values("rise_time_s"))) > 1  # the plants differ


def _json(d):
    import json

    from nseca.io.jsonout import to_jsonable

    return json.dumps(to_jsonable(d), sort_keys=True)
