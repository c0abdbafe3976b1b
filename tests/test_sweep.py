"""The sweep runner: one process, local workers and a Dask cluster give the same rows; nothing finished is lost."""

import json

import pytest

import sampledata as sd
from traffic import sweep
from traffic.ovm import OVM
from traffic.ring import RingRoad
from traffic.studies import ErrorRow


def _limit(alpha):
    """A real, cheap point: the exact hold limit of a 4-vehicle ring with drivers' alpha."""
    ring = RingRoad(4, 80.0, OVM(alpha=alpha))
    return ErrorRow(alpha, float(sd.periodic_hold_limit(ring.sampled_data(ring.h2_controller()))), 0.0)


KEYS = [0.3, 0.45, 0.6, 0.75]


def _run(tmp_path, name, **cfg):
    with sweep.config(**cfg):
        rows = sweep.resume(tmp_path / name, ErrorRow, KEYS, lambda r: r.level, _limit)
    return [(r.level, r.simulated, r.theory) for r in rows]  # the unused fields are nan


def test_one_process_two_workers_and_a_dask_cluster_agree(tmp_path):
    distributed = pytest.importorskip("distributed", reason="the cluster extra (dask.distributed) is not installed")
    serial = _run(tmp_path, "serial.jsonl")
    assert [r[0] for r in serial] == KEYS and len({r[1] for r in serial}) == 4
    assert _run(tmp_path, "local.jsonl", jobs=2) == serial
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        assert _run(tmp_path, "dask.jsonl", scheduler=cluster.scheduler_address) == serial
    for name in ("serial", "local", "dask"):
        assert len((tmp_path / f"{name}.jsonl").read_text().splitlines()) == 4


def test_an_interrupted_sweep_resumes_without_recomputing(tmp_path):
    path = tmp_path / "rows.jsonl"
    calls = []

    def killed_at_third(level):
        if len(calls) == 2:
            raise KeyboardInterrupt  # the run is killed here
        calls.append(level)
        return ErrorRow(level, 2 * level, 0.0)

    with pytest.raises(KeyboardInterrupt):
        sweep.resume(path, ErrorRow, KEYS, lambda r: r.level, killed_at_third)
    assert len(path.read_text().splitlines()) == 2
    again = []
    rows = sweep.resume(path, ErrorRow, KEYS, lambda r: r.level,
                        lambda level: again.append(level) or ErrorRow(level, 2 * level, 0.0))
    assert again == KEYS[2:] and [r.simulated for r in rows] == [2 * k for k in KEYS]


def test_a_torn_last_line_is_skipped_with_a_warning(tmp_path):
    path = tmp_path / "rows.jsonl"
    path.write_text(json.dumps({"level": 0.3, "simulated": 1.0, "theory": 0.0}) + "\n"
                    + '{"level": 0.45, "simul')  # killed while writing
    with pytest.warns(sweep.SweepWarning, match="skipped an unreadable line"):
        rows = sweep.resume(path, ErrorRow, KEYS, lambda r: r.level, lambda k: ErrorRow(k, 5.0, 0.0))
    assert [r.simulated for r in rows] == [1.0, 5.0, 5.0, 5.0]
    with pytest.warns(sweep.SweepWarning):  # the torn line stays, but every new row is on its own line
        assert sweep.read_rows(path, ErrorRow, lambda r: r.level).keys() == set(KEYS)


def test_a_failing_point_is_recorded_and_the_sweep_goes_on(tmp_path):
    path = tmp_path / "rows.jsonl"

    def fragile(level):
        if level == 0.45:
            raise ValueError("no such driver")
        return ErrorRow(level, level, 0.0)

    with pytest.warns(sweep.SweepWarning, match="1 of 4 points failed"):
        rows = sweep.resume(path, ErrorRow, KEYS, lambda r: r.level, fragile)
    assert [r.level for r in rows] == [0.3, 0.6, 0.75]
    assert sweep.failed_points(path) == {0.45: "ValueError: no such driver"}
    rows = sweep.resume(path, ErrorRow, KEYS, lambda r: r.level, lambda k: ErrorRow(k, k, 0.0))
    assert [r.level for r in rows] == KEYS


def test_bad_sweep_settings():
    with pytest.raises(ValueError, match="jobs must be an integer >= 0"):
        sweep.SweepConfig(jobs=-1)
