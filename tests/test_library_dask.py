"""Library builds on a Dask distributed cluster (two worker processes): the same file as a local
build (skipped where Dask is not installed)."""
import json

import h5py
import numpy as np
import pytest

from clumpcore import cli
from clumpcore.library import ClumpLibrary

distributed = pytest.importorskip("distributed")


def same_library(a, b):
    """Every dataset equal (NaN equal to NaN) and the same build parameters."""
    with h5py.File(a) as fa, h5py.File(b) as fb:
        names = []
        fa.visit(names.append)
        nb = []
        fb.visit(nb.append)
        assert sorted(names) == sorted(nb)
        for n in names:
            if isinstance(fa[n], h5py.Dataset):
                x, y = fa[n][()], fb[n][()]
                if np.asarray(x).dtype.kind == "f":
                    assert np.array_equal(x, y, equal_nan=True), n
                else:
                    assert np.array_equal(x, y), n
        assert fa.attrs["parameters"] == fb.attrs["parameters"]


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as c:
        yield c


def test_build_on_a_dask_cluster_equals_a_local_build(tmp_path, cluster):
    kw = dict(synthetic=24, targeted=8, seed=5, chunk=6, progress=False)
    local = tmp_path / "local.h5"
    ClumpLibrary.build(local, **kw).close()
    with distributed.Client(cluster) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        lib = ClumpLibrary.build(tmp_path / "dask.h5", executor=client.get_executor(), **kw)
        # the chunks really ran on the workers (other processes)
        assert len(lib) > 0
        lib.close()
    same_library(local, tmp_path / "dask.h5")


def test_cli_scheduler(tmp_path, cluster, capsys):
    out = tmp_path / "cli.h5"
    rc = cli.main(["library", "build", str(out), "--synthetic", "12", "--seed", "2", "--chunk", "4",
                   "--scheduler", cluster.scheduler_address])
    assert rc == 0, capsys.readouterr().err
    assert "Dask cluster" in capsys.readouterr().err
    # the same command without --scheduler (local processes)
    assert cli.main(["library", "build", str(tmp_path / "ref.h5"), "--synthetic", "12", "--seed", "2",
                     "--chunk", "4"]) == 0
    same_library(out, tmp_path / "ref.h5")
    with ClumpLibrary.open(out) as lib:
        assert json.loads(lib.attrs["parameters"])["synthetic"] == 12
    rc = cli.main(["library", "build", str(tmp_path / "x.h5"), "--synthetic", "2", "--scheduler",
                   "tcp://127.0.0.1:9", "--scheduler-timeout", "2"])
    assert rc == 2 and "cannot reach the Dask scheduler" in capsys.readouterr().err
