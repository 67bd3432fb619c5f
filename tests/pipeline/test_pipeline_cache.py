"""Caching, atomic writes and sweeps of the pipeline stage."""
from __future__ import annotations

import os

import numpy as np
import pytest

from asedesign.errors import InputError
from asedesign.pipeline import Cache, atomic_write_text, grid, input_hash, monte_carlo, run_sweep


def test_hash_depends_on_values_not_identity():
    a = {"k": np.linspace(0, 1, 16), "mach": 0.0, "mesh": [6, 8, 6]}
    b = {"mesh": [6, 8, 6], "mach": 0.0, "k": np.linspace(0, 1, 16).copy()}
    assert input_hash(a) == input_hash(b)
    b["k"] = b["k"] * (1 + 1e-15)  # any change of an input changes the key
    assert input_hash(a) != input_hash(b)
    assert input_hash(a, "v1") != input_hash(a, "v2")


def test_cache_roundtrip_and_miss(tmp_path):
    c = Cache(tmp_path / "cache")
    calls = []

    def compute():
        calls.append(1)
        return {"Q": np.arange(6.0).reshape(2, 3) + 1j}

    got, hit = c.get_or_compute("gaf", "abc", compute)
    assert not hit and len(calls) == 1
    again, hit = c.get_or_compute("gaf", "abc", compute)
    assert hit and len(calls) == 1
    np.testing.assert_array_equal(again["Q"], got["Q"])
    assert Cache(tmp_path / "off", enabled=False).load("gaf", "abc") is None


def test_crash_during_write_leaves_no_partial_file(tmp_path, monkeypatch):
    target = tmp_path / "summary.json"

    def boom(src, dst):
        raise KeyboardInterrupt("killed")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_text(target, "{}")
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []  # no temp file left behind


def _square(case):
    return case["x"] ** 2 + case.get("y", 0.0)


def test_sweep_local_processes_in_case_order():
    cases = grid(x=[1.0, 2.0, 3.0], y=[0.0, 0.5])
    res = run_sweep(_square, cases, max_workers=2)
    assert res.results == tuple(c["x"] ** 2 + c["y"] for c in cases)


def _worker_blas_threads(case):
    from threadpoolctl import threadpool_info

    return sorted({i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"})


def test_sweep_workers_pinned_to_one_blas_thread():
    cases = grid(x=[1.0, 2.0])
    assert all(r == [1] for r in run_sweep(_worker_blas_threads, cases, max_workers=2).results)
    with pytest.raises(InputError, match="blas_threads"):
        run_sweep(_square, cases, blas_threads=0)


def test_sweep_dask_equals_local():
    distributed = pytest.importorskip("dask.distributed")
    cases = monte_carlo(6, seed=3, x=0.1)
    local = run_sweep(_square, cases, max_workers=2)
    with distributed.LocalCluster(n_workers=1, processes=False, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        remote = run_sweep(_square, cases, executor=client)
    assert remote.results == local.results


def test_bad_sweep_input():
    with pytest.raises(InputError, match="x"):
        grid(x=[])
    with pytest.raises(InputError, match="n"):
        monte_carlo(0, seed=1, EI=0.1)
