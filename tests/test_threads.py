"""One BLAS thread inside every public computation, the user's setting back after it, warnings at the user's line."""

import inspect
import warnings

import control
import numpy as np
import pytest
import threadpoolctl

import sampledata as sd


def blas_threads() -> dict[str, int]:
    return {m["filepath"]: m["num_threads"] for m in threadpoolctl.threadpool_info() if m["user_api"] == "blas"}


def one(threads: dict[str, int]) -> bool:
    return set(threads.values()) == {1}


def test_every_public_function_of_sampledata_runs_on_one_blas_thread():
    # the decorator itself, and a check of the loop's kind that computes nothing
    exempt = {"one_blas_thread", "require_static"}
    functions = [name for name in sd.__all__ if inspect.isfunction(getattr(sd, name)) and name not in exempt]
    assert len(functions) > 40
    missing = [name for name in functions if not getattr(getattr(sd, name), "__one_blas_thread__", False)]
    assert missing == []


def test_one_thread_inside_and_the_users_setting_restored_after():
    with threadpoolctl.threadpool_limits(2, user_api="blas"):
        before = blas_threads()
        seen = sd.one_blas_thread(blas_threads)()
        nested = sd.one_blas_thread(lambda: sd.one_blas_thread(blas_threads)())()
        after = blas_threads()
    assert 2 in before.values()  # at least one library that threads (a single-threaded build stays at 1)
    assert one(seen) and one(nested)
    assert after == before


def test_the_users_setting_is_restored_when_the_call_raises():
    def boom():
        raise sd.InvalidValueError("bad")

    with threadpoolctl.threadpool_limits(2, user_api="blas"):
        before = blas_threads()
        with pytest.raises(sd.InvalidValueError):
            sd.one_blas_thread(boom)()
        assert blas_threads() == before


def test_a_large_factorisation_gets_the_users_threads_back():
    from sampledata._blas import THREADED_ORDER, blas_threads_for

    def inside(order):
        with blas_threads_for(order):
            return blas_threads()

    with threadpoolctl.threadpool_limits(2, user_api="blas"):
        before = blas_threads()
        assert one(sd.one_blas_thread(inside)(THREADED_ORDER - 1))
        assert sd.one_blas_thread(inside)(THREADED_ORDER) == before
        assert inside(THREADED_ORDER) == before  # outside a limited call nothing changes


def test_a_deprecation_inside_a_wrapped_call_points_at_the_callers_line():
    loop = sd.SampledDataSystem(control.ss([[0.0]], [[1.0]], [[1.0]], 0), [[1.0]])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sd.periodic_hold_limit(loop, full_output=True)
    ours = [w for w in caught if issubclass(w.category, DeprecationWarning)]
    assert ours and all(w.filename == __file__ for w in ours)
    assert np.isfinite(float(sd.periodic_hold_limit(loop)))
