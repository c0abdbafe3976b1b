"""traffic reproduce on a reduced grid: every figure, every table, a report with the paper beside ours."""

import csv
import re

import matplotlib
import pytest

from traffic import plots, studies
from traffic.cli import main
from traffic.reproduce import Plan, reproduce
from traffic.tables import to_frame, write_csv

matplotlib.use("Agg")

TINY = Plan(trajectories=2, horizon=60.0, deltas=(3,), sensitivity={"k_mult": (0.2, 1.0)}, joint=(1, 7),
            parts=("alpha",), d_nv=(0.0, 0.1), d_v=(0.0, 0.13), sigma=(0.0, 0.2), lk_delay=False, name="tiny")

FIGURES = ["fig2_uncontrolled", "fig3_hold_1.59", "fig3_hold_2.29", "table_iii", "fig4a_sensitivity", "fig4b_joint",
           "fig5_lyapunov_parts", "fig6_ov_function", "fig7_gain_profiles", "fig8_human_error"]


@pytest.mark.slow
def test_reproduce_writes_every_figure_table_and_the_report(tmp_path):
    report = reproduce(tmp_path, plan=TINY)
    text = report.read_text()
    for name in FIGURES:
        assert (tmp_path / f"{name}.png").stat().st_size > 0 and f"({name}.png)" in text
    for name in ("headline", "table_iii", "sensitivity", "joint", "lyapunov_parts", "magnitude_error",
                 "vanishing_error", "reaction_delay"):
        assert (tmp_path / f"{name}.csv").read_text().count("\n") >= 2
    row = re.search(r"\| default ring \(H2 gain\), simulation hold limit \(s\) \| [^|]+ \| 1\.66 \| (\d\.\d\d) \|",
                    text)
    assert row and abs(float(row.group(1)) - 1.66) < 0.1
    assert "The Q convention" in text and "Wall time" in text
    # every row of the comparison names its method and criterion and gives a reason
    table = text.split("## Paper against ours")[1].split("\n\n")[1].splitlines()[2:]
    assert len(table) >= 8
    for line in table:
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert len(cells) == 6 and cells[1] and cells[5], line
    assert "Cor. 1 feasibility" in text and "Cor. 1 max_margin" in text
    sentences = [x.strip() for x in re.split(r"(?<=[.;])\s", text.split("## Where and why")[1].split("## Figures")[0])
                 if len(x.strip()) > 30]
    assert len(sentences) == len(set(sentences)), "a generated sentence repeats itself"
    assert "## Verdicts one grid step above" in text
    # a simulated limit never exceeds the exact periodic limit of the same loop
    for name, sim, exact in (("table_iii", "simulation", "exact"), ("sensitivity", "simulation", "exact"),
                             ("joint", "simulation", "exact"), ("reaction_delay", "simulated", "exact")):
        with (tmp_path / f"{name}.csv").open() as fh:
            for r in csv.DictReader(fh):
                assert float(r[sim]) <= float(r[exact]), (name, r)
    # a second run resumes every study from disk
    rows_before = (tmp_path / "sensitivity.jsonl").read_text()
    reproduce(tmp_path, plan=TINY)
    assert (tmp_path / "sensitivity.jsonl").read_text() == rows_before


def test_each_new_figure_draws_from_a_small_table(tmp_path):
    parts = studies.lyapunov_parts("alpha", (0.4, 0.6))
    assert all(r.bound > 0 and r.sigma_max_P > 0 for r in parts)
    plots.lyapunov_parts_figure(parts)[0].savefig(tmp_path / "5.png")
    plots.ov_function_figure([0, 20, 40], [0, 15, 30], (20, 15), (20, 15))[0].savefig(tmp_path / "6.png")
    plots.gain_profile_figure({"a": [[1, 2, 3, 4]], "b": [[0, 1, 0, 1]]})[0].savefig(tmp_path / "7.png")
    path = write_csv(parts, tmp_path / "parts.csv")
    assert path.read_text().splitlines()[0] == "parameter,value,sigma_max_P,sigma_max_A,sigma_max_A1,bound"
    pd = pytest.importorskip("pandas", reason="pandas is optional")
    assert list(to_frame(parts)["value"]) == [0.4, 0.6] and isinstance(to_frame(parts), pd.DataFrame)


def test_joint_scenarios_keep_the_equilibrium_inside():
    assert len(studies.JOINT_SCENARIOS) == 7
    for sc in studies.JOINT_SCENARIOS:
        assert sc["s_st"] < 20.0 < sc["s_go"]
    with pytest.raises(ValueError, match="numbered 1..7"):
        studies.scenario("joint", 8)


def test_cli_reproduce_refuses_a_bad_scheduler(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:  # refused as the command line is read, before any work
        main(["reproduce", "--out", str(tmp_path), "--quick", "--jobs", "-1"])
    assert stop.value.code == 2
    assert "--jobs: expected an integer >= 0" in capsys.readouterr().err
