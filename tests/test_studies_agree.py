"""The study commands keep one set of habits: the same payload, impact and --set options,
the same record columns in every table they write, quantiles of the valid runs, and
"on the bound" judged relative to the bound's width."""

from __future__ import annotations

import math

import numpy as np
import pytest

from qzs import cli
from qzs import sweep as qs
from qzs.studies import montecarlo, optimize, question

MASS, DROP = "50", "0.4"  # kg, m: one payload and one drop for every command
SET = ("--set", "k_stop=5000000")  # a parameter no command sets itself
QUICK = ("--threads", "--workers", "1", "--no-progress", "--tolerance", "1e-6")


def run_cli(argv):
    status = cli.main(argv)
    assert status in (0, question.EXIT_NO_FEASIBLE), argv
    return status


def test_every_command_writes_the_same_record_columns(fmu_copy, tmp_path):
    fmu = ("--fmu", str(fmu_copy))
    payload = ("--mass", MASS, "--drop-height", DROP)
    grid = ("--stroke-limit", "0.3", "--b0", "600", "2400", "2", "--x-star", "0.02", "0.28", "2")
    run_cli(["design", *fmu, *payload, *grid, *SET, *QUICK, "--out", str(tmp_path / "design")])
    run_cli(["optimize", *fmu, *payload, *grid, *SET, *QUICK, "--maxiter", "2", "--popsize", "4",
             "--out", str(tmp_path / "optimize")])
    run_cli(["montecarlo", *fmu, *payload, *SET, *QUICK, "--param", "b0=normal:1178:20", "--samples", "20",
             "--no-plots", "--format", "csv", "--out", str(tmp_path / "montecarlo")])
    design = qs.read_table(tmp_path / "design" / "sweep_design_study.csv")
    # run: the design's first scenario as a table (its FMU settings), the same --set.
    plan = qs.plan_for(fmu_copy)
    scen = design[[c for c in design.columns if c in plan.settable or c in qs.RESERVED]].iloc[:1]
    scen = scen.drop(columns=["k_stop"])
    scen_path = qs.write_table(scen, tmp_path / "scenarios.csv")
    run_cli(["run", str(scen_path), *fmu, *SET, *QUICK, "--format", "csv", "--out", str(tmp_path / "run")])
    tables = dict(run=qs.read_table(tmp_path / "run" / "run.csv"), design=design,
                  optimize=qs.read_table(tmp_path / "optimize" / "optimize_rows.csv"),
                  montecarlo=qs.read_table(tmp_path / "montecarlo" / "montecarlo_samples.csv"))
    # The record columns: every output of the FMU, status, error and the derived ones.
    record = set(tables["run"].columns) - set(scen.columns) - {"k_stop"}
    assert record >= set(qs.RESULT_OUTPUTS) | {"status", "error"} | set(question.DERIVED_COLUMNS)
    for name, table in tables.items():
        assert record <= set(table.columns), (name, sorted(record - set(table.columns)))
        # The same payload and the same --set in every table (exact: these are the
        # values the commands set, not results).
        assert (table["k_stop"] == 5e6).all(), name
        assert (table["m"] == 50.0).all(), name
        assert (table["status"] == "ok").all(), name
    # The same drop for the studies: the impact velocity of a 0.4 m drop at g = 9.82.
    for name in ("design", "optimize", "montecarlo"):
        assert (tables[name]["v_start"] == math.sqrt(2.0 * 9.82 * 0.4)).all(), name


def test_montecarlo_holds_the_drop_height_while_the_mass_varies(fmu_copy, tmp_path):
    argv = ["montecarlo", "--fmu", str(fmu_copy), *QUICK, "--mass", MASS, "--drop-height", DROP,
            "--param", "m=normal:50:2", "--samples", "30", "--no-plots", "--out", str(tmp_path)]
    status, summary = montecarlo.run_montecarlo(cli.build_parser().parse_args(argv))
    assert status == 0
    table = qs.read_table(tmp_path / "montecarlo_samples.parquet")
    # A drop from a fixed height: every sample hits at sqrt(2 g H), whatever its mass.
    assert (table["v_start"] == math.sqrt(2.0 * 9.82 * 0.4)).all()
    assert table["m"].std() > 0.5  # the payload varies (sd 2 kg)
    # The isolator is the paper's design scaled to 50 kg and this drop, as design's.
    scaled = question.scaled_design(50.0, 50.0 * 9.82 * 0.4)
    assert (table["b0"] == scaled["b0"]).all() and (table["x_star"] == scaled["x_star"]).all()
    assert "Payload 50 kg" in summary["design"]


def test_montecarlo_refuses_two_impacts_and_several_cases(fmu_copy):
    base = ["montecarlo", "--fmu", str(fmu_copy), "--samples", "5"]
    for extra in (["--drop-height", "0.4", "--param", "energy=uniform:100:200"],
                  ["--drop-height", "0.3", "0.6", "--param", "b0=normal:1000:10"]):
        with pytest.raises(question.UsageError):
            montecarlo.run_montecarlo(cli.build_parser().parse_args(base + extra))


def test_an_optimum_near_a_bound_is_on_the_bound():
    """The README's question once ended 1.3e-6 of the range's width from the lower bound
    of x_star, which an absolute 1e-6 of the width let pass: within 1e-3 of the width
    is on the bound, farther is not."""
    bounds = [(600.0, 2400.0), (0.02, 0.28)]
    width = np.array([hi - lo for lo, hi in bounds])
    near = [1500.0, 0.02 + 1.3e-6 * width[1]]
    assert optimize.bounds_reached(["b0", "x_star"], near, bounds) == [
        f"x_star = {near[1]:.5g} is at the lower bound (0.02, within 0.001 of the range)"]
    assert optimize.bounds_reached(["b0", "x_star"], [2400.0 - 0.9e-3 * width[0], 0.1], bounds)[0].startswith(
        "b0 = ")
    assert optimize.bounds_reached(["b0", "x_star"], [600.0 + 1.1e-3 * width[0], 0.1], bounds) == []


@pytest.mark.parametrize("name, content, message", [
    ("missing.csv", None, "missing.csv: cannot read: No such file or directory"),
    ("ragged.csv", b"m,b0\n142.85,3366.69\n1,2,3\n", "ragged.csv: Error tokenizing data. C error: Expected 2 fields in line 3"),
    ("latin1.csv", b"m,b0,note\n142.85,3366.69,caf\xe9\n", "latin1.csv:2: not UTF-8 text (byte 0xe9)"),
    ("empty.csv", b"", "empty.csv: No columns to parse from file"),
    ("broken.parquet", b"not parquet", "broken.parquet: not a Parquet table"),
])
def test_run_names_a_table_it_cannot_read(fmu_copy, tmp_path, capsys, name, content, message):
    # `qzs run`'s own input: a usage error naming the file and the problem (and the line
    # where the reader tells it), no traceback; each was one before.
    path = tmp_path / name
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(SystemExit) as e:
        cli.main(["run", str(path), "--fmu", str(fmu_copy), "--out", str(tmp_path / "out"), *QUICK])
    assert e.value.code == 2
    assert message in capsys.readouterr().err


def test_a_table_with_excels_byte_order_mark_reads_its_first_column(tmp_path):
    # pandas' parser skips the mark (the vibration tools' own CSV reader had to be
    # taught to); this keeps it so for the scenario tables
    path = tmp_path / "excel.csv"
    path.write_bytes(b"\xef\xbb\xbfm,b0\r\n142.85,3366.69\r\n")
    assert list(qs.read_table(path).columns) == ["m", "b0"]  # not "\ufeffm"
