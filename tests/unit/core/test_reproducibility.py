"""asedesign.reproducibility: the BLAS thread limit is applied, restored, and checked."""
import numpy as np
import pytest
from threadpoolctl import threadpool_info

from asedesign.errors import InputError
from asedesign.reproducibility import blas_threads, check_blas_threads, environment


def _threads():
    return {i["filepath"]: i["num_threads"] for i in threadpool_info()}


def _restored(before):
    """Every pool loaded before the block has its thread count back (pools loaded inside may be new)."""
    now = _threads()
    return all(now[f] == t for f, t in before.items())


def test_limit_applied_and_restored():
    from threadpoolctl import threadpool_limits

    _outer = threadpool_limits(limits=2)  # the test session runs with one thread: start from two
    before = _threads()
    assert 2 in before.values()
    with blas_threads(1) as n:
        assert n == 1
        assert all(t == 1 for t in _threads().values())
        # still computes (a product large enough for a threaded BLAS to split)
        a = np.arange(300 * 300, dtype=float).reshape(300, 300) / 9e4
        assert np.allclose(a @ np.eye(300), a)
    assert _restored(before)
    _outer.restore_original_limits()


def test_none_changes_nothing():
    before = _threads()
    with blas_threads(None) as n:
        assert n is None
        assert _threads() == before


def test_restored_after_an_error():
    before = _threads()
    with pytest.raises(RuntimeError):
        with blas_threads(1):
            raise RuntimeError("inside")
    assert _restored(before)


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "2"])
def test_bad_thread_counts_name_the_parameter(bad):
    with pytest.raises(InputError) as e:
        check_blas_threads(bad)
    assert e.value.name == "blas_threads"
    with pytest.raises(ValueError):
        with blas_threads(bad):
            pass


def test_environment_records_versions_and_pools():
    env = environment(1)
    assert env["packages"]["numpy"] == np.__version__
    assert env["blas_threads"] == 1
    assert all({"library", "version", "num_threads"} <= set(p) for p in env["blas"])


def test_run_design_refuses_bad_threads_before_work(tmp_path):
    from asedesign.pipeline.design import run_design
    from asedesign.problem import load_problem

    with pytest.raises(InputError) as e:
        run_design(load_problem(), out_dir=tmp_path / "o", blas_threads=0)
    assert e.value.name == "blas_threads"
    assert not (tmp_path / "o").exists()


def test_pools_loaded_late_are_covered_and_env_restored(monkeypatch):
    """slycot ships its own OpenBLAS and is imported lazily: the limit imports it first (a missed pool of
    2 threads changed the seed-wing design); the thread variables hold the limit inside, then come back."""
    import os

    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "7")
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    with blas_threads(1):
        assert os.environ["OPENBLAS_NUM_THREADS"] == "1" and os.environ["OMP_NUM_THREADS"] == "1"
        files = [i["filepath"] for i in threadpool_info()]
        assert all(t == 1 for t in _threads().values())
        pytest.importorskip("slycot")
        assert any("slycot" in f for f in files)
    assert os.environ["OPENBLAS_NUM_THREADS"] == "7" and "OMP_NUM_THREADS" not in os.environ
