"""Non-dominated sorting (qzs.vibration.pareto) against the definition, pair by pair."""

from __future__ import annotations

import numpy as np
import pytest

from qzs.vibration import pareto


def dominated_by_definition(values):
    """A row is dominated when some other row is <= in every objective and < in one."""
    n = len(values)
    out = []
    for i in range(n):
        out.append(any(all(values[j][k] <= values[i][k] for k in range(len(values[i])))
                       and any(values[j][k] < values[i][k] for k in range(len(values[i])))
                       for j in range(n) if j != i))
    return np.array(out)


def test_pareto_flags_are_the_non_dominated_rows():
    rng = np.random.default_rng(2)
    for n, k in [(1, 2), (7, 2), (60, 2), (40, 3)]:
        v = rng.uniform(size=(n, k)).round(2)  # rounding makes ties, which must not dominate
        np.testing.assert_array_equal(pareto.pareto_flags(v), ~dominated_by_definition(v.tolist()))


def test_duplicates_are_both_on_the_front_and_ranks_peel_fronts():
    v = np.array([[1.0, 2.0], [1.0, 2.0], [2.0, 1.0], [2.0, 2.0], [3.0, 3.0]])
    np.testing.assert_array_equal(pareto.pareto_flags(v), [True, True, True, False, False])
    np.testing.assert_array_equal(pareto.ranks(v), [0, 0, 0, 1, 2])


def test_pareto_csv_flags_are_recomputed_from_its_own_columns(tmp_path):
    import argparse
    import csv

    import pandas as pd

    from qzs.vibration import objectives

    rng = np.random.default_rng(8)
    n = 40
    designs = pd.DataFrame(dict(design=np.arange(n), b0=rng.uniform(1e3, 7e3, n), x_star=rng.uniform(0.05, 0.7, n),
                                c_v=np.zeros(n), feasible=rng.uniform(size=n) > 0.2,
                                a_body_peak=rng.uniform(20, 40, n), SEAT=rng.uniform(0.5, 1.2, n)))
    flagged = objectives.pareto_table(designs, ["a_body_peak", "SEAT"])
    objectives.write_pareto(flagged[flagged["feasible"]], ["a_body_peak", "SEAT"], tmp_path,
                            swept=("b0", "x_star", "c_v"))
    with open(tmp_path / "pareto.csv") as fh:
        rows = list(csv.reader(fh, skipinitialspace=True))
    assert rows[0] == ["b0", "x_star", "c_v", "a_body_peak", "SEAT", "pareto"]
    table = [[float(v) for v in r[3:5]] for r in rows[1:]]
    flags = [r[5] == "true" for r in rows[1:]]
    assert len(table) == int(designs["feasible"].sum())  # every feasible design, no other
    np.testing.assert_array_equal(flags, ~dominated_by_definition(table))
    assert (tmp_path / "pareto.png").stat().st_size > 0
    # the command's option handling: a vibration objective alone is paired with a_body_peak
    args = argparse.Namespace(objective=["SEAT"], vibration_psd=None, vibration_flat=[1.0, 20.0, 1.0],
                              vibration_duration=20.0, vibration_seed=0)
    objectives.resolve(args, {"a_body_peak": None, "stroke": None})
    assert args.objectives == ["a_body_peak", "SEAT"] and args.objective == "a_body_peak"


def test_design_with_an_impact_and_a_vibration_objective_writes_the_front(fmu_copy, tmp_path):
    import csv

    from qzs import cli

    status = cli.main(["design", "--energy", "2000", "--b0", "1683.345", "3366.69", "2", "--x-star", "0.07",
                       "0.35", "2", "--objective", "a_body_peak", "--objective", "SEAT", "--vibration-flat", "1",
                       "20", "1", "--vibration-duration", "10", "--fmu", str(fmu_copy), "--out", str(tmp_path),
                       "--workers", "1", "--threads", "--no-progress"])
    assert status == 0
    with open(tmp_path / "pareto.csv") as fh:
        rows = list(csv.reader(fh, skipinitialspace=True))
    assert rows[0] == ["b0", "x_star", "c_v", "a_body_peak", "SEAT", "pareto"]
    table = [[float(v) for v in r[3:5]] for r in rows[1:]]
    assert table and all(0 < s < 2 for _, s in table)
    # the flags are the table's own non-dominated rows
    np.testing.assert_array_equal([r[5] == "true" for r in rows[1:]], ~dominated_by_definition(table))
    assert (tmp_path / "pareto.png").stat().st_size > 0


def paper_line(out):
    """(a_body_peak, SEAT) of the printed line on the paper's design."""
    import re

    m = re.search(r"the paper's design \(scaled[^)]*\): a_body_peak (\S+)\s+SEAT (\S+)", out)
    assert m, out
    return float(m.group(1)), float(m.group(2))


def test_design_marks_the_paper_design_off_the_grid_with_its_on_grid_values(fmu_copy, tmp_path, capsys):
    # The same question twice: a grid holding the paper's design (2000 J: b0 3366.69 N,
    # x_star 0.35 m) and one without it. Off the grid it is evaluated apart, by the same
    # runs and rules, so its values are the on-grid row's, bit for bit.
    from qzs import cli

    common = ["design", "--energy", "2000", "--objective", "a_body_peak", "--objective", "SEAT",
              "--vibration-flat", "1", "20", "1", "--vibration-duration", "10", "--fmu", str(fmu_copy),
              "--workers", "1", "--threads", "--no-progress"]
    assert cli.main(common + ["--b0", "1683.345", "3366.69", "2", "--x-star", "0.07", "0.35", "2",
                              "--out", str(tmp_path / "on")]) == 0
    on = paper_line(capsys.readouterr().out)
    assert cli.main(common + ["--b0", "3366.69", "5050", "2", "--x-star", "0.07", "0.14", "2",
                              "--out", str(tmp_path / "off")]) == 0
    out = capsys.readouterr().out
    assert "the paper's design (scaled, not on the grid)" in out
    assert paper_line(out) == on


def test_optimize_with_two_objectives_searches_the_front(fmu_copy, tmp_path, capsys):
    import csv
    import json

    from qzs import cli

    status = cli.main(["optimize", "--energy", "2000", "--b0", "1683.345", "5050", "3", "--x-star", "0.07",
                       "0.35", "3", "--objective", "a_body_peak", "--objective", "SEAT", "--vibration-flat", "1",
                       "20", "1", "--vibration-duration", "10", "--maxiter", "3", "--popsize", "4",
                       "--fmu", str(fmu_copy), "--out", str(tmp_path), "--workers", "1"])
    assert status == 0
    with open(tmp_path / "pareto.csv") as fh:
        rows = list(csv.reader(fh, skipinitialspace=True))
    assert rows[0] == ["b0", "x_star", "c_v", "a_body_peak", "SEAT", "pareto"]
    table = np.array([[float(v) for v in r[:5]] for r in rows[1:]])
    # inside the bounds, and the flags are the table's own non-dominated rows
    assert np.all((table[:, 0] >= 1683.345) & (table[:, 0] <= 5050) & (table[:, 1] >= 0.07) & (table[:, 1] <= 0.35))
    np.testing.assert_array_equal([r[5] == "true" for r in rows[1:]], ~dominated_by_definition(table[:, 3:5]))
    summary = json.loads((tmp_path / "optimize.json").read_text())
    s = summary["search"]
    assert s["population"] == 8 and s["generations"] == 3 and s["designs_evaluated"] == 8 * 4
    assert s["front_size"] == sum(r[5] == "true" for r in rows[1:])
    # the paper's design starts in the population: it is the first design evaluated
    paper = summary["paper_design"]
    assert (paper["b0"], paper["x_star"]) == pytest.approx((3366.69, 0.35))
    # the README's grid question: its paper design is infeasible (its rebound leaves the
    # fit's valid range), and so it is not in pareto.csv
    assert not paper["feasible"]
    assert "the scaled paper design" in capsys.readouterr().out.lower()
    assert (tmp_path / "pareto.png").stat().st_size > 0


def test_design_names_its_own_vibration_options_in_errors(fmu_copy, tmp_path, capsys):
    # the floor's checks are random's, whose options are --duration and --flat; design's
    # are --vibration-duration and --vibration-flat (the message named the wrong ones)
    from qzs import cli

    with pytest.raises(SystemExit) as e:
        cli.main(["design", "--energy", "2000", "--objective", "SEAT", "--vibration-flat", "1", "20", "1",
                  "--vibration-duration", "5", "--fmu", str(fmu_copy), "--out", str(tmp_path)])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "--vibration-flat: --vibration-duration: 5 s is shorter than 10 periods" in err


def test_optimize_with_two_objectives_and_no_feasible_design_says_so(fmu_copy, tmp_path, capsys):
    from qzs import cli

    status = cli.main(["optimize", "--energy", "2000", "--stroke-limit", "0.01", "--objective", "a_body_peak",
                       "--objective", "stroke", "--maxiter", "2", "--popsize", "3", "--fmu", str(fmu_copy),
                       "--out", str(tmp_path), "--workers", "1"])
    assert status == 3  # a 0.01 m stroke holds no 2000 J impact
    assert "**No feasible design**: none of the 18 designs evaluated" in capsys.readouterr().out
