"""The design tool (qzs design, qzs run --plot) answers a user's question:
a payload mass, impact cases and a stroke limit give a feasible optimum and the design
map; rows that leave the valid range of the spring characteristic are marked exactly
(checked against x_min < -x0 of the same rows); an optimum on the boundary of a swept
range is marked "on the grid edge"; every option has its help text; a half-sine shock
is stepped accurately (against the closed-form solution of a linear isolator).

The validity and end-state outputs of SPEC 2.2 (in_valid_range, t_left_valid_range,
stroke_margin, stop_contacts, x_offset, t_last_stick, residual_amplitude) are REQUIRED
here: the tests that read them fail on an FMU built without them.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
import pandas as pd
import pytest

from qzs import cli
from qzs import sweep as qs
from qzs.studies import design as design_study
from qzs.studies import question

NEW_OUTPUTS = ("in_valid_range", "t_left_valid_range", "stroke_margin", "stop_contacts", "x_offset",
               "t_last_stick", "residual_amplitude")
# The columns every design x case row must carry (SPEC 2.2's validity and end-state outputs).
ROW_COLUMNS = ["b0", "x_star", "case", "in_valid_range", "t_left_valid_range", "x", "stuck", "x_offset",
               "t_last_stick", "residual_amplitude", "stroke_margin", "stop_contacts", "x_max", "x_min",
               "a_body_peak", "F_base_peak", "E_dissipated", "status", "feasible", "infeasible_reason", "valid"]
MASS = 50.0  # kg: a payload other than the paper's 142.85 kg


@pytest.fixture(scope="module")
def plan(fmu_copy):
    return qs.plan_for(fmu_copy)


def require_new_outputs(plan):
    """These tests check the FMU's own validity and end-state outputs: an FMU without
    them fails here (nothing is skipped)."""
    assert not [n for n in NEW_OUTPUTS if n in plan.missing], \
        f"the FMU lacks the SPEC 2.2 outputs {plan.missing}: build it from main (./build-fmu)"


def design(fmu, tmp_path, *options):
    """Runs the design study in this process on 2 Dask threads; (status, summary)."""
    argv = ["design", "--fmu", str(fmu), "--threads", "--workers", "2", "--no-progress",
            "--out", str(tmp_path), *options]
    return design_study.run_design(cli.build_parser().parse_args(argv))


def feasible_by_hand(table, stroke_limit):
    """Feasibility of each design from the raw row columns, independently of the tool's
    own evaluation: every case ran, x_max within the limit, in the valid range."""
    row_ok = ((table["status"] == "ok") & (table["x_max"] <= stroke_limit)
              & table["in_valid_range"].astype(bool))
    return row_ok.groupby([table["b0"], table["x_star"]]).all()


def test_design_for_a_users_mass_energies_and_stroke_limit(fmu_copy, plan, tmp_path):
    require_new_outputs(plan)
    limit = 0.25  # m
    status, out = design(fmu_copy, tmp_path, "--mass", str(MASS), "--energy", "100,250",
                         "--stroke-limit", str(limit), "--b0", "500", "2500", "5", "--x-star", "0.03", "0.2", "4")
    assert status == 0
    best = out["best"]
    assert best is not None and best["feasible"]

    csv = qs.read_table(tmp_path / "sweep_design_study.csv")
    assert len(csv) == 5 * 4 * 2
    for col in ROW_COLUMNS:
        assert col in csv.columns, col
    ok = csv["status"] == "ok"
    assert ok.all(), csv.loc[~ok, "error"].tolist()
    for col in NEW_OUTPUTS + ("x", "stuck"):
        assert csv[col].notna().all(), f"{col}: the FMU declares it, so every row has a value"
    # The FMU was given the stroke limit: its stroke margin is measured from it, and the
    # rebound limit is the scaled design's x_stroke_min (both extremes from the same run:
    # they agree to the last bits; 1e-12 m allows the subtraction's rounding).
    lam = question.length_scale(MASS, 250.0)
    margin = np.minimum(limit - csv["x_max"], csv["x_min"] - (-0.3 * lam))
    assert np.allclose(csv["stroke_margin"], margin, rtol=0, atol=1e-12)

    # The optimum is the least worst-case a_body_peak among the designs that are
    # feasible by the raw columns, and every one of its cases meets the constraints.
    feasible = feasible_by_hand(csv, limit)
    assert feasible.any() and not feasible.all(), "the grid must hold feasible and infeasible designs"
    worst = csv.groupby(["b0", "x_star"])["a_body_peak"].max()[feasible]
    assert (best["b0"], best["x_star"]) == worst.idxmin()
    assert best["objective"] == worst.min()
    rows = csv[(csv["b0"] == best["b0"]) & (csv["x_star"] == best["x_star"])]
    assert (rows["x_max"] <= limit).all() and rows["in_valid_range"].astype(bool).all()
    assert (rows["t_left_valid_range"] == -1.0).all()

    # The edge marking agrees with where the optimum lies on the grid.
    for name in ("b0", "x_star"):
        on_edge = best[name] in (csv[name].min(), csv[name].max())
        assert on_edge == any(e.startswith(f"{name} =") for e in out["edges"]), (name, out["edges"])

    import matplotlib.image

    png = matplotlib.image.imread(tmp_path / "sweep_design_study.png")
    assert png.shape[0] > 200 and png.shape[1] > 200
    text = (tmp_path / "sweep_design_study.md").read_text()
    assert "Best feasible design" in text and f"{len(csv)} runs" in text


def test_rows_that_leave_the_valid_range_are_marked_exactly(fmu_copy, plan, tmp_path):
    """A sweep in which about half the designs rebound below -x0 (where the tanh fit no
    longer holds): in_valid_range is false exactly on those rows, by an independent
    criterion read from the same rows (x_min < -x0, SPEC 1), and they are infeasible."""
    require_new_outputs(plan)
    status, out = design(fmu_copy, tmp_path, "--mass", str(MASS), "--drop-height", "0.5",
                         "--stroke-limit", "1.0", "--b0", "500", "2200", "8", "--x-star", "0.05", "0.2", "2")
    table = out["table"]
    assert (table["status"] == "ok").all()
    x0 = table["x0"]
    below = table["x_min"] < -x0
    # The sweep's premise: both kinds, about half each, and no row so close to the
    # boundary that the criterion is ambiguous (1e-9 m is far above the event location's
    # error, far below the rebounds' distances from -x0).
    assert 0.25 <= below.mean() <= 0.75, below.mean()
    assert ((table["x_min"] + x0).abs() > 1e-9).all()
    assert (table["in_valid_range"].astype(bool) == ~below).all()
    assert (table["valid"].astype(bool) == ~below).all()
    assert (table["valid_source"] == "FMU in_valid_range").all()
    assert (table["t_left_valid_range"][below] > 0).all()
    assert (table["t_left_valid_range"][~below] == -1.0).all()
    assert (table["infeasible_reason"].str.contains("left valid range") == below).all()
    assert (table["feasible"] == ~below).all()  # the stroke limit binds nowhere here
    assert status == 0  # some designs stay in range

    # `run` on the same scenarios: its table carries the same flags, and --plot draws them.
    scen = table[[c for c in table.columns if c in plan.settable or c in qs.RESERVED]]
    scen_path = qs.write_table(scen, tmp_path / "scenarios.csv")
    assert cli.main(["run", str(scen_path), "--out", str(tmp_path), "--format", "csv", "--fmu", str(fmu_copy),
                     "--threads", "--no-progress", "--plot"]) == 0
    res = qs.read_table(tmp_path / "run.csv")
    for col in NEW_OUTPUTS:
        assert col in res.columns
    assert (res["in_valid_range"].astype(bool) == ~below.values).all()
    assert (res["x_max"].values == table["x_max"].values).all()  # the same runs, bit for bit
    assert (tmp_path / "run.png").stat().st_size > 10_000


def test_an_optimum_on_the_boundary_of_a_swept_range_is_marked(fmu_copy, plan, tmp_path):
    """Least stroke: more friction always shortens the stroke, so the optimum lies at
    the largest b0 swept, and the report must say so."""
    status, out = design(fmu_copy, tmp_path, "--mass", str(MASS), "--drop-height", "0.3", "0.5", "2",
                         "--objective", "stroke", "--b0", "1200", "2400", "4", "--x-star", "0.05", "0.15", "3")
    assert status == 0
    best, designs = out["best"], out["designs"]
    assert best["b0"] == designs["b0"].max()
    assert any("b0 =" in e and "largest b0 swept" in e for e in out["edges"]), out["edges"]
    text = (tmp_path / "sweep_design_study.md").read_text()
    assert "**On the grid edge**" in text and "largest b0 swept" in text
    # Least stroke among the feasible designs, from the raw rows.
    feasible = designs[designs["feasible"]]
    assert best["objective"] == feasible["objective"].min()


def test_with_end_stops_a_row_with_a_stop_contact_is_infeasible(fmu_copy, plan, tmp_path):
    """--end-stops puts the lower stop at the stroke limit: a design whose stroke reaches
    it bottoms out. The contact count must be positive exactly where the body passed a
    stroke limit (x_max > x_stroke_max or x_min < x_stroke_min, read from the same rows),
    and those rows are infeasible."""
    require_new_outputs(plan)
    assert plan.has("end_stops")
    limit = 0.22  # m: between the strokes of the softest and the stiffest design below
    status, out = design(fmu_copy, tmp_path, "--mass", str(MASS), "--drop-height", "0.5", "--end-stops",
                         "--stroke-limit", str(limit), "--b0", "800", "2400", "5", "--x-star", "0.05", "0.05", "1")
    table = out["table"]
    assert (table["status"] == "ok").all(), table["error"].tolist()
    assert (table["end_stops"].astype(bool)).all() and (table["x_stroke_max"] == limit).all()
    passed = (table["x_max"] > table["x_stroke_max"]) | (table["x_min"] < table["x_stroke_min"])
    assert passed.any() and not passed.all(), "the sweep must hold designs with and without contact"
    # No row grazes a limit (1e-9 m: far above the event location's error).
    assert ((table["x_max"] - limit).abs() > 1e-9).all()
    contact = table["stop_contacts"] > 0
    assert (contact == passed).all()
    assert ((table["stroke_margin"] < 0) == passed).all()
    assert (table["infeasible_reason"].str.contains("end stop contact") == contact).all()
    assert not table.loc[contact, "feasible"].any()
    assert status == 0


def test_grid_edges_names_the_parameter_and_the_side():
    grid = dict(b0=np.array([1.0, 2.0, 3.0]), x_star=np.array([0.1, 0.2]), c_v=np.array([0.0]))
    assert question.grid_edges(dict(b0=2.0, x_star=0.15, c_v=0.0), grid) == []  # inner; c_v not swept
    edges = question.grid_edges(dict(b0=3.0, x_star=0.1, c_v=0.0), grid)
    assert len(edges) == 2
    assert "b0" in edges[0] and "largest" in edges[0]
    assert "x_star" in edges[1] and "smallest" in edges[1]
    grid["c_v"] = np.array([0.0, 50.0])
    assert question.grid_edges(dict(b0=2.0, x_star=0.15, c_v=0.0), grid) == ["c_v = 0 N.s/m is the smallest c_v swept"]


def test_no_feasible_design_exits_with_status_3(fmu_copy, tmp_path):
    # A stroke limit of 1 mm for a 0.5 m drop: no friction design of the grid holds it.
    argv = ["design", "--fmu", str(fmu_copy), "--threads", "--no-progress", "--out", str(tmp_path),
            "--mass", str(MASS), "--drop-height", "0.5", "--stroke-limit", "0.001", "--b0", "1000", "2000", "2",
            "--x-star", "0.1", "0.1", "1"]
    assert cli.main(argv) == question.EXIT_NO_FEASIBLE
    assert "No feasible design" in (tmp_path / "sweep_design_study.md").read_text()
    assert (tmp_path / "sweep_design_study.png").exists()


def test_every_option_of_every_subcommand_has_help():
    parser = cli.build_parser()
    subparsers = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)][0]
    assert {"run", "design", "montecarlo", "optimize", "scale"} <= set(subparsers.choices)
    for name, sub in subparsers.choices.items():
        text = " ".join(sub.format_help().split())
        for action in sub._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            label = action.option_strings[0] if action.option_strings else action.dest
            assert action.help and len(action.help) > 15, (name, label)
            shown = action.option_strings[0] if action.option_strings else (action.metavar or action.dest)
            assert shown in text, (name, label)
            # Every option says its default ("default: 2", or "default: none / off / not used").
            if action.option_strings:
                assert "default" in action.help, (name, label)


def test_missing_outputs_are_empty_columns_never_values():
    """With an FMU built before SPEC 2.2's outputs the columns exist but are empty, and
    validity falls back to x_min >= -x0 (tanh fit), said in the source."""
    plan = qs.Plan(settable={}, reals=(), booleans=(), default_stop_time=2.0, default_tolerance=None,
                   missing=NEW_OUTPUTS, starts=dict(x0=0.045, spring_model=1))
    df = pd.DataFrame(dict(x0=[0.01, 0.01, 0.01], x_min=[-0.02, -0.005, np.nan],
                           status=["ok", "ok", "error"], error=["", "", "boom"]))
    full = qs.with_missing_columns(df, plan)
    for name in NEW_OUTPUTS:
        assert full[name].isna().all(), name
    assert list(full.columns[-2:]) == ["status", "error"]
    valid, source = question.validity(full, plan)
    assert source.startswith("fallback x_min >= -x0")
    assert valid[0] == False  # noqa: E712 - x_min -0.02 < -x0 = -0.01
    assert valid[1] == True  # noqa: E712
    assert pd.isna(valid[2])  # a failed run is neither


def linear_pulse_response(m, c_lin, peak, duration):
    """Closed form: undamped linear isolator (x'' = g - a_base - c_lin (x + x0) / m) at rest
    in equilibrium, a_base = peak sin(pi t / T) on [0, T]. Returns the largest excursion
    above equilibrium (during the pulse, or the free oscillation's amplitude after it)."""
    w, W = math.sqrt(c_lin / m), math.pi / duration
    amp = -peak / (w * w - W * W)  # y'' + w^2 y = -peak sin(W t)
    t = np.linspace(0.0, duration, 200_001)
    y = amp * (np.sin(W * t) - W / w * np.sin(w * t))
    y_end, v_end = y[-1], amp * (W * math.cos(W * duration) - W * math.cos(w * duration))
    return max(y.max(), math.hypot(y_end, v_end / w))


def test_a_half_sine_pulse_matches_the_closed_form_solution(fmu_copy):
    m, c_lin, x0, g = MASS, 10911.0, 0.045, 9.82
    peak, duration = -30.0 * g, 0.006  # 30 g for 6 ms, pushing the base up into the body
    table = pd.DataFrame([
        dict(m=m, spring_model=3, friction_model=0, c_lin=c_lin, x0=x0, v_start=0.0, start_in_equilibrium=True,
             pulse_peak=peak, pulse_duration=duration, stop_time=0.3),
        dict(m=m, a_base=1.0, pulse_peak=peak, pulse_duration=duration)])  # both: refused
    res = qs.run_local(table, fmu_copy, tolerance=1e-11)
    assert res["status"][0] == "ok", res["error"][0]
    x_eq = m * g / c_lin - x0
    want = x_eq + linear_pulse_response(m, c_lin, peak, duration)
    # 1e-6 relative: the 64-step quadratic input is 7e-8 off, the integrator 1e-11; the
    # closed form's pulse maximum is sampled on 2e5 points (1e-10 relative).
    assert res["x_max"][0] == pytest.approx(want, rel=1e-6)
    assert res["status"][1] == "error" and "a_base" in res["error"][1]
