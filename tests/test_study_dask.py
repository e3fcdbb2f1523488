"""The study's tests as tasks on a Dask distributed cluster (two worker processes): the same
summary as a local run, each test resumable where it ran (skipped where Dask is not installed)."""
import json
import os

import pytest

from clumpcore import cli, study

distributed = pytest.importorskip("distributed")

FAST = dict(samples=120, checkpoints=3, box_grains=0.0)
KEYS = ("soil", "seed", "status", "N", "n", "phi_p", "psi_p", "phi_mob", "phi_split_peak", "psi_max", "phi_cs")


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as c:
        yield c


def rows(s):
    return [{k: r.get(k) for k in KEYS} for r in s["rows"]]


def test_study_on_a_dask_cluster_equals_a_local_run(tmp_path, cluster):
    kw = dict(scale=0.1, seeds=2, soils=["GB"], overrides=FAST, progress=False, figures=False)
    local = study.run_study(str(tmp_path / "local"), **kw)
    with distributed.Client(cluster) as client:
        pids = set(client.run(os.getpid).values())
        assert len(pids) == 2 and os.getpid() not in pids
        remote = study.run_study(str(tmp_path / "dask"), executor=client.get_executor(), **kw)
    assert remote["tests_done"] == 2
    assert rows(remote) == rows(local)
    # each test's folder was written where it ran: results and checkpoints, as a local test's
    for seed in (0, 1):
        d = tmp_path / "dask" / "tests" / f"GB_seed{seed}"
        assert (d / "results.json").exists() and (d / "checkpoints").is_dir()


def test_cli_study_scheduler_resumes_tests_from_their_checkpoints(tmp_path, cluster, capsys):
    out = str(tmp_path / "s")
    args = ["study", "paper", "--out", out, "--soils", "GB", "--seeds", "2", "--scale", "0.1",
            "--samples", "120", "--checkpoints", "3", "--box-grains", "0"]
    assert cli.main(args) == 0
    with open(os.path.join(out, "summary.json")) as f:
        first = json.load(f)
    # seed 1 loses its results but keeps its checkpoints: resumed on the cluster, it continues
    # from them; seed 0 is read back untouched
    seed0 = os.path.join(out, "tests", "GB_seed0", "results.json")
    stamp = os.path.getmtime(seed0)
    os.unlink(os.path.join(out, "tests", "GB_seed1", "results.json"))
    capsys.readouterr()
    rc = cli.main(args + ["--resume", "--scheduler", cluster.scheduler_address])
    err = capsys.readouterr().err
    assert rc == 0, err
    assert "Dask cluster" in err and "1 tests sent" in err
    with open(os.path.join(out, "summary.json")) as f:
        again = json.load(f)
    assert rows(again) == rows(first)
    assert os.path.getmtime(seed0) == stamp


def test_cli_scheduler_unreachable_is_one_line(tmp_path, capsys):
    rc = cli.main(["study", "paper", "--out", str(tmp_path / "u"), "--soils", "GB", "--seeds", "1",
                   "--scheduler", "tcp://127.0.0.1:9", "--scheduler-timeout", "2"])
    err = capsys.readouterr().err
    assert rc == 2 and "cannot reach the Dask scheduler" in err and "Traceback" not in err
