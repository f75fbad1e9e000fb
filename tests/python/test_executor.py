# SPDX-License-Identifier: MIT
"""The sweeps' executors (tvid.experiment.executor): in-process, the local process pool and a
Dask cluster give the same results; ``tvid tune --scheduler`` on a local Dask cluster writes the
tuned.json of the local run, and identify-eval's figures on it are the in-process ones."""
import json

import pytest

from tvid.cli import main
from tvid.experiment import identify_eval as ie
from tvid.experiment import executor
from tvid.experiment.executor import InProcess, LocalPool, make_executor


def _square_plus(x, shared=0):
    return x * x + shared


@pytest.mark.parametrize("ex", [InProcess(), LocalPool(2)], ids=["in-process", "pool"])
def test_local_executors_map_in_order(ex):
    with ex:
        assert ex.map(_square_plus, range(7)) == [x * x for x in range(7)]
        assert ex.map(_square_plus, range(7), shared=10) == [x * x + 10 for x in range(7)]
        assert sorted(ex.imap_unordered(_square_plus, range(5))) == [0, 1, 4, 9, 16]


def test_make_executor_picks_by_options():
    assert isinstance(make_executor(1), InProcess)
    with make_executor(3) as ex:
        assert isinstance(ex, LocalPool) and ex.workers == 3


@pytest.fixture(scope="module")
def dask_cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        yield cluster.scheduler_address


TUNE = ["tune", "--participants", "2", "--gen-cohort", "none", "--corr-cohorts", "none",
        "--estimators", "arx", "--no-reports", "--no-plots", "--no-progress"]


def _without_timings(obj):
    if isinstance(obj, dict):
        return {k: _without_timings(v) for k, v in obj.items() if k not in ("tuning", "seconds")}
    if isinstance(obj, list):
        return [_without_timings(v) for v in obj]
    return obj


def test_dask_executor_maps_with_shared_data(dask_cluster):
    with make_executor(1, dask_cluster) as ex:
        assert ex.workers == 2 and "dask" in ex.where
        assert ex.map(_square_plus, range(9), shared=5) == [x * x + 5 for x in range(9)]


def test_identify_eval_on_dask_equals_in_process(dask_cluster):
    kw = dict(n_pilots=1, models=["nm"], ratios=[0.15])
    here = ie.run_evaluation(**kw)
    with make_executor(1, dask_cluster) as ex:
        there = ie.run_evaluation(executor=ex, **kw)
    assert json.dumps(ie.to_json(there)) == json.dumps(ie.to_json(here))


def test_tune_on_dask_cluster_matches_local_run(dask_cluster, tmp_path, capsys):
    assert main(TUNE + ["--out-dir", str(tmp_path / "local")]) == 0
    assert main(TUNE + ["--out-dir", str(tmp_path / "dask"), "--scheduler", dask_cluster]) == 0
    capsys.readouterr()
    local, dask = (json.loads((tmp_path / d / "tuned.json").read_text()) for d in ("local", "dask"))
    assert _without_timings(dask) == _without_timings(local)
    assert "tuning" in local


def test_scheduler_unreachable_is_a_usage_error(capsys, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(executor, "CONNECT_TIMEOUT", 1.0)
    assert main(["identify-eval", "--pilots", "1", "--remnant", "nm", "--ratio", "0.15",
                 "--scheduler", "tcp://127.0.0.1:9", "--no-progress"]) == 2
    assert "--scheduler" in capsys.readouterr().err
