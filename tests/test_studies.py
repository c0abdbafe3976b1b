import math

import pytest

import traffic
import traffic.studies as st
from traffic import sweep


def test_checkpoint_resumes_without_recomputing(tmp_path, monkeypatch):
    path = tmp_path / "mag.jsonl"
    # at 0.1 m/s^2 the 30 s run's decaying start still dominates its end: 0.5 shows the error's band
    kw = dict(levels=(0.0, 0.5), trajectories=3, horizon=30.0, checkpoint=path)
    first = st.magnitude_error_study(**kw)
    assert len(path.read_text().splitlines()) == 2
    assert first[1].simulated > first[0].simulated       # the bound grows with the error
    assert first[1].theory > 0

    def boom(*args, **kwargs):
        raise AssertionError("recomputed a finished row")

    monkeypatch.setattr(st, "simulate", boom)
    again = st.magnitude_error_study(**kw)
    assert repr(again) == repr(first)  # (nan != nan, so compare the text)
    # A new level is computed (and hits the patched simulator): recorded as failed, the sweep goes on.
    with pytest.warns(sweep.SweepWarning, match="1 of 1 points failed"):
        rows = st.magnitude_error_study(**{**kw, "levels": (0.0, 0.5, 0.2)})
    assert repr(rows) == repr(first)
    assert sweep.failed_points(path) == {0.2: "AssertionError: recomputed a finished row"}


@pytest.mark.slow
def test_table_iii_designs_hold_longer_than_h2():
    # Li, Dong, Wu Table III: Cor. 1 designs reach 2.71 s (Delta_in = 1) to 4.55 s (Delta_in = 3)
    # in simulation against 1.66 s for the H2 gain.
    rows = st.table_iii(deltas=(1, 3), objectives=("feasibility", "max_margin"))
    for row in rows:
        assert row.certified and row.exact >= row.delta_in
        assert row.simulation > 1.66


@pytest.mark.slow
def test_k_mult_sweep_lengthens_the_hold():
    # Paper: 4.78 s at k_mult = 0.2 against 1.66 s at 1.
    rows = {r.value: r for r in st.sensitivity("k_mult", (0.2, 1.0))}
    assert rows[1.0].simulation == pytest.approx(1.66)
    assert rows[0.2].simulation > 2 * rows[1.0].simulation
    assert rows[0.2].lk <= rows[0.2].exact and rows[1.0].lk <= rows[1.0].exact


@pytest.mark.slow
def test_reaction_delay_simulation_follows_the_exact_delayed_limit():
    for row in st.reaction_delay_study(levels=(0.0, 0.2, 0.4)):
        assert row.simulated <= row.exact + 0.01
        assert row.simulated >= row.exact - 0.1
        # The certificate covers aperiodic holds, so it stays below the exact periodic limit.
        assert 0 < row.lk <= row.exact


def test_sweep_plot_draws_rows():
    from traffic.plots import sweep

    rows = (st.ErrorRow(0.0, 1.0, 0.5), st.ErrorRow(0.1, 2.0, 1.0))
    fig, ax = sweep(rows, "level", ("simulated", "theory"))
    assert len(ax.lines) == 2 and list(ax.lines[0].get_ydata()) == [1.0, 2.0]


def test_study_cli_writes_rows_and_figure_and_resumes(tmp_path, capsys, monkeypatch):
    from traffic.cli import main

    argv = ["study", "human-error", "--n", "5", "--length", "100", "--out", str(tmp_path), "--trajectories", "2",
            "--horizon", "30",
            "--d-nv", "0", "0.1", "--d-v", "0", "--sigma", "0", "0.3"]
    assert main(argv) == 0
    assert (tmp_path / "human_error.png").stat().st_size > 0
    assert len((tmp_path / "magnitude.jsonl").read_text().splitlines()) == 2
    assert len((tmp_path / "reaction_delay.jsonl").read_text().splitlines()) == 2
    first = capsys.readouterr().out
    assert "reaction delay" in first

    def boom(*args, **kwargs):
        raise AssertionError("recomputed a finished row")

    monkeypatch.setattr(st, "simulation_hold_limit", boom)
    monkeypatch.setattr(st, "simulate", boom)
    assert main(argv) == 0                     # every row is read back, nothing simulated again
    assert capsys.readouterr().out == first


def test_study_cli_table_iii_on_a_small_ring(tmp_path, capsys):
    from traffic.cli import main

    argv = ["study", "table-iii", "--n", "5", "--length", "100", "--out", str(tmp_path), "--trajectories", "2",
            "--horizon", "60", "--deltas", "1", "--objectives", "max_margin"]
    assert main(argv) == 0
    data = sweep.load_line((tmp_path / "table_iii.jsonl").read_text())
    row = st.DesignRow(**{k: tuple(v) if isinstance(v, list) else v for k, v in data.items()})
    assert row.certified and row.exact >= 1.0 and row.simulation > 0
    out = capsys.readouterr().out
    assert "max_margin" in out and "paper" in out and (tmp_path / "table_iii.png").exists()


def test_scenario_changes_one_parameter_and_rejects_bad_ones():
    ring, K = st.scenario("beta", 1.1)
    assert ring.ovm.beta == 1.1 and ring.ovm.alpha == 0.6 and ring.n == 20
    ring, K = st.scenario("n", 16)
    assert ring.n == 16 and K.shape == (1, 32)
    ring, K = st.scenario("k_mult", 0.5)
    assert K == pytest.approx(0.5 * traffic.RingRoad().h2_controller())
    with pytest.raises(ValueError, match="parameter must be 'joint' or one of"):
        st.scenario("gamma_u", 1.0)
    with pytest.raises(ValueError, match="n must be an integer"):
        st.scenario("n", 20.5)


def test_study_cli_sensitivity_prints_table_ii(tmp_path, capsys):
    from traffic.cli import main

    argv = ["study", "sensitivity", "--n", "5", "--length", "100", "--out", str(tmp_path), "--trajectories", "2",
            "--horizon", "60", "--parameter", "beta", "--values", "0.9", "1.1"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "Table II" in out and "beta" in out and (tmp_path / "sensitivity.png").exists()
    rows = [sweep.load_line(line) for line in (tmp_path / "sensitivity.jsonl").read_text().splitlines()]
    rows.sort(key=lambda r: r["value"])  # the file holds them in the order they finished (--jobs: every core)
    assert [r["value"] for r in rows] == [0.9, 1.1]
    assert all(r["lk"] <= r["exact"] for r in rows)
    # More damping (beta) makes the uncontrolled ring less string-unstable.
    assert rows[1]["string_stability"] > rows[0]["string_stability"]
    assert main(["study", "sensitivity", "--out", str(tmp_path), "--parameter", "beta", "alpha",
                 "--values", "1"]) == 2


def test_timing_study_resumes_and_its_limits_order_the_answers(tmp_path, capsys):
    from traffic.cli import main

    argv = ["study", "timing", "--out", str(tmp_path), "--n", "5", "--length", "100", "--means", "0.5", "2.5",
            "--spreads", "1", "--trajectories", "4", "--horizon", "60", "--jitter-delays", "0.2"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "exponential" in out and (tmp_path / "timing.png").exists()
    # the checkpoints are standard JSON: an infinite cost is written "Infinity", read back by sweep.load_line
    saved = [sweep.load_line(line) for line in (tmp_path / "timing.limits.jsonl").read_text().splitlines()]
    limits = {(r["family"], r["spread"]): r["limit"] for r in saved}
    sure = {(r["family"], r["spread"]): r["almost_sure"] for r in saved}
    rows = [sweep.load_line(line) for line in (tmp_path / "timing.points.jsonl").read_text().splitlines()]
    assert len(rows) == 4 and len(limits) == 4
    jitter = sweep.load_line((tmp_path / "timing.jitter.jsonl").read_text())
    assert 0 < jitter["lifted"] <= jitter["upper"] and 0 < jitter["frequency"] <= jitter["upper"]
    assert "jitter margin at a period of 1 s" in out
    # the certified hold is at most the periodic limit; exponential holds lose mean-square stability
    # before uniform holds on [0, a] do (their long tail)
    assert limits[("certified", 0.0)] <= limits[("periodic", 0.0)]
    assert limits[("exponential", 0.0)] < limits[("uniform", 1.0)]
    # the certified exponent is at most half the log of the mean-square radius's bound: almost-sure stability
    # is certified wherever mean-square stability is proved (up to the bisection's 1 %)
    for key in (("uniform", 1.0), ("exponential", 0.0)):
        assert sure[key] >= limits[key] * (1 - 0.02)
    assert "almost sure" in out
    for r in rows:  # each row's radius is on the right side of its family's limit, and the cost finite with it
        limit = limits[(r["family"], r["spread"])]
        assert (r["radius"] < 1) == (r["mean"] < limit) == math.isfinite(r["cost"])
    before = (tmp_path / "timing.points.jsonl").read_text()
    assert main(argv) == 0  # resumed: nothing computed again
    assert (tmp_path / "timing.points.jsonl").read_text() == before
    assert main([*argv[:-8], "--spreads", "1.5"]) == 2
