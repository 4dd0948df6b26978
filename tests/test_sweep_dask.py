"""The Dask sweep tool (qzs/sweep.py): a small sweep on a 2-worker LocalCluster
reproduces, row for row, a direct fmpy loop over the same scenarios; a failing
scenario becomes an error row without losing the batch; the tables round-trip through
CSV and Parquet."""

from __future__ import annotations

import math
import shutil

import numpy as np
import pandas as pd
import pytest

from qzs import sweep as qs

TOL = 1e-8


@pytest.fixture(scope="module")
def client():
    from distributed import Client

    cluster = qs.local_cluster(n_workers=2, threads_per_worker=1, processes=True)
    c = Client(cluster)
    c.wait_for_workers(2)
    yield c
    c.close()
    cluster.close()


def scenarios():
    m = 142.85
    v = lambda e: math.sqrt(2 * e / m)  # noqa: E731
    return pd.DataFrame([
        dict(scenario="paper", v_start=v(2000), b0=3366.69, x_star=0.35, friction_model=2, stop_time=2.0),
        dict(scenario="soft", v_start=v(500), b0=1500.0, x_star=0.2, friction_model=2, stop_time=2.0),
        dict(scenario="hard", v_start=v(4000), b0=5300.0, x_star=0.5, friction_model=2, stop_time=1.5),
        dict(scenario="constant", v_start=v(2000), b0=2805.57, x_star=0.35, friction_model=1, stop_time=2.0),
        dict(scenario="defaults", v_start=np.nan, b0=np.nan, x_star=np.nan, friction_model=np.nan,
             stop_time=np.nan),
        dict(scenario="stuck", v_start=v(3000), b0=5000.0, x_star=0.3, friction_model=2, stop_time=3.0),
    ])


def direct_fmpy_loop(fmu, table, outputs):
    """What a user writes without the tool: fmpy.simulate_fmu per scenario (a fresh
    instance each, the run sliced into communication steps), last values read."""
    import fmpy

    unzipdir = fmpy.extract(str(fmu))
    md = fmpy.read_model_description(unzipdir)
    try:
        rows = []
        for rec in table.to_dict("records"):
            start = {k: v for k, v in rec.items()
                     if k not in qs.RESERVED and not (isinstance(v, float) and math.isnan(v))}
            if "friction_model" in start:
                start["friction_model"] = int(start["friction_model"])
            stop = rec["stop_time"] if not math.isnan(rec["stop_time"]) else 2.0
            r = fmpy.simulate_fmu(unzipdir, model_description=md, validate=False, start_values=start,
                                  stop_time=stop, output_interval=stop / 8, relative_tolerance=TOL,
                                  output=outputs)
            rows.append({name: r[name][-1] for name in outputs})
        return rows
    finally:
        shutil.rmtree(unzipdir, ignore_errors=True)


def test_sweep_on_local_cluster_reproduces_a_direct_fmpy_loop(fmu_copy, client):
    table = scenarios()
    res = qs.run_sweep(table, fmu_copy, client=client, tolerance=TOL, batch_size=2, progress=False)
    assert list(res["scenario"]) == list(table["scenario"])
    assert (res["status"] == "ok").all(), res["error"].tolist()
    plan = qs.plan_for(fmu_copy)
    outputs = plan.output_names()
    for name in ["x_max", "x_min", "a_body_peak", "E_dissipated", "x", "v", "stuck"]:
        assert name in outputs
    direct = direct_fmpy_loop(fmu_copy, table, outputs)
    for i, want in enumerate(direct):
        got = res.iloc[i]
        for name in outputs:
            if isinstance(want[name], (bool, np.bool_)):
                assert bool(got[name]) == bool(want[name]), (table["scenario"][i], name)
            else:
                assert got[name] == pytest.approx(float(want[name]), rel=1e-12, abs=1e-12), \
                    (table["scenario"][i], name)
    # The two workers shared the work, and the same sweep in this process is identical.
    local = qs.run_local(table, fmu_copy, tolerance=TOL)
    pd.testing.assert_frame_equal(res, local)
    assert res.loc[res["scenario"] == "stuck", "stuck"].item()


def test_a_failing_scenario_becomes_an_error_row(fmu_copy, client):
    table = pd.DataFrame([
        dict(m=142.85, b0=3000.0), dict(m=-1.0, b0=3000.0), dict(m=142.85, b0=-5.0),
        dict(m=142.85, b0=3000.0)])
    res = qs.run_sweep(table, fmu_copy, client=client, tolerance=TOL, batch_size=4, progress=False)
    assert list(res["status"]) == ["ok", "error", "error", "ok"]
    assert "m" in res["error"][1] and res["error"][1]
    assert "b0" in res["error"][2]
    assert math.isnan(res["x_max"][1]) and pd.isna(res["stuck"][1])
    # The instance recovered: the rows after the failures equal the first.
    for name in ["x_max", "x_min", "E_dissipated", "x", "v"]:
        assert res[name][3] == res[name][0]
    assert res["error"][0] == "" and res["error"][3] == ""


def test_unknown_column_is_refused_before_running(fmu_copy):
    with pytest.raises(ValueError, match="bogus"):
        qs.run_local(pd.DataFrame([dict(bogus=1.0)]), fmu_copy)


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_table_round_trip(fmu_copy, tmp_path, suffix):
    table = pd.concat([scenarios().iloc[:3], pd.DataFrame([dict(scenario="bad", v_start=-np.inf)])],
                      ignore_index=True)
    path = qs.write_table(table, tmp_path / f"scenarios{suffix}")
    back = qs.read_table(path)
    pd.testing.assert_frame_equal(back, table, check_dtype=False)
    res = qs.run_local(back, fmu_copy, tolerance=TOL)
    assert list(res["status"]) == ["ok", "ok", "ok", "error"]
    out = qs.write_table(res, tmp_path / f"results{suffix}")
    again = qs.read_table(out)
    pd.testing.assert_frame_equal(again, res, check_dtype=False)
    assert again["x_max"][0] == res["x_max"][0]  # 17 significant digits: exact


def test_runner_log_messages_stay_their_own_and_outlive_no_runner(fmu_copy, capfd):
    """fmpy's formatting proxy keeps one logger per process. Each runner's messages must
    reach that runner only, and a runner freed before another FMU of the process logs
    must not leave that FMU calling freed memory (it crashed fmpy.simulate_fmu with a
    segmentation fault after a sweep in the same process)."""
    import gc

    import fmpy

    first, second = qs.FmuRunner(fmu_copy), qs.FmuRunner(fmu_copy)
    # The paper's run rebounds below -x0: the FMU warns (SPEC 1, tanh fit out of range).
    assert first.run({}, tolerance=TOL)["status"] == "ok"
    assert any("left the range where the restoring-force characteristic" in m for _, _, m in first.messages), first.messages
    assert second.messages == []
    assert second.run(dict(m=-1.0))["status"] == "error"
    assert not any("left the range where the restoring-force characteristic" in m for _, _, m in second.messages)
    del first, second
    gc.collect()
    capfd.readouterr()
    r = fmpy.simulate_fmu(str(fmu_copy), stop_time=2.0, output=["x_min"])  # logs the same warning
    assert r["x_min"][-1] < -0.045
    assert "left the range where the restoring-force characteristic" in capfd.readouterr().out  # fmpy's own logger printed it
