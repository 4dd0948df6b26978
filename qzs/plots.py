"""The studies' plots: a run's summary panels, the design study's map over (b0, x_star),
the Monte Carlo's histograms and sensitivities."""

from __future__ import annotations

import math

import numpy as np

# The panels of `qzs run --plot` without X:Y pairs.
SUMMARY_PANELS = ("x_max", "x_min", "a_body_peak", "x_offset")


def parse_plot_spec(spec, columns):
    """'X:Y,X:Y' -> [(X, Y)]; checks the names against the result's columns."""
    pairs = []
    for item in spec.split(","):
        if item.count(":") != 1:
            raise SystemExit(f"--plot {spec!r}: each panel is X:Y (two column names), not {item!r}")
        x, y = (s.strip() for s in item.split(":"))
        for name in (x, y):
            if name != "row" and name not in columns:
                raise SystemExit(f"--plot: no column {name!r} in the result; columns: {', '.join(columns)}, row")
        pairs.append((x, y))
    return pairs


def default_axis(res, scenario_columns):
    """The first scenario column with more than one numeric value among the runs that
    succeeded (a failed row is not plotted, so it must not choose the axis), else the
    row number."""
    import pandas as pd

    ok = res["status"] == "ok"
    for c in scenario_columns:
        if c in ("scenario", "tolerance"):
            continue
        values = pd.to_numeric(res.loc[ok, c], errors="coerce")
        if len(values) and values.notna().all() and values.nunique() > 1:
            return c
    return "row"


def plot_run(res, plan, spec, path, scenario_columns):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    from .studies.question import validity

    if spec == "summary":
        x = default_axis(res, scenario_columns)
        ys = [y if not (y == "x_offset" and "x_offset" in plan.missing) else "x" for y in SUMMARY_PANELS]
        pairs = [(x, y) for y in ys]
    else:
        pairs = parse_plot_spec(spec, list(res.columns))
    ok = res["status"] == "ok"
    valid, source = validity(res, plan)
    contact = (res["stop_contacts"].fillna(0) > 0) if "stop_contacts" not in plan.missing else \
        pd.Series(False, index=res.index)
    n = len(pairs)
    cols = 2 if n > 1 else 1
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6.0 * cols, 4.2 * rows), squeeze=False)
    for ax, (xc, yc) in zip(axes.flat, pairs):
        xv = pd.Series(np.arange(len(res)), index=res.index) if xc == "row" else pd.to_numeric(res[xc], errors="coerce")
        yv = pd.Series(np.arange(len(res)), index=res.index) if yc == "row" else pd.to_numeric(res[yc], errors="coerce")
        inside = ok & (valid == True)  # noqa: E712 - boolean with NA
        outside = ok & (valid == False)  # noqa: E712
        ax.plot(xv[inside], yv[inside], "o", ms=4, color="C0", label="in the valid range")
        ax.plot(xv[outside], yv[outside], "x", ms=6, color="red",
                label=f"left the valid range ({source.split(' (')[0]})")
        if contact.any():
            ax.plot(xv[ok & contact], yv[ok & contact], "^", ms=7, mfc="none", color="orange",
                    label="end stop contact")
        if yc not in ("row",) and yv[ok].isna().all():
            ax.text(0.5, 0.5, f"{yc}: not available from this FMU", transform=ax.transAxes, ha="center")
        names = dict(row="row number", x="x at the end, m", x_offset="x_offset at the end, m")
        ax.set_xlabel(names.get(xc, xc))
        ax.set_ylabel(names.get(yc, yc))
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    failed = int((~ok).sum())
    fig.suptitle(f"{len(res)} scenarios" + (f", {failed} failed (not shown)" if failed else ""), fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def cell_edges(values):
    """Cell boundaries around sorted grid values (midpoints; a single value gets +-5 %)."""
    v = np.asarray(values, dtype=float)
    if len(v) == 1:
        half = 0.05 * abs(v[0]) if v[0] else 0.5
        return np.array([v[0] - half, v[0] + half])
    mids = (v[1:] + v[:-1]) / 2
    return np.concatenate([[v[0] - (mids[0] - v[0])], mids, [v[-1] + (v[-1] - mids[-1])]])


HATCHES = {"x_max > stroke limit": "///", "left valid range": "xx", "end stop contact": "..",
           "x_min < rebound limit": "\\\\\\", "run failed": "oo"}


def plot_design(q, designs, best, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch, Rectangle

    from .studies.question import OBJECTIVES

    a = q.args
    _, unit, label, _ = OBJECTIVES[a.objective]
    c_v = best["c_v"] if best is not None else q.grid["c_v"][0]
    sl = designs[np.isclose(designs["c_v"], c_v)]
    b0s, xss = np.sort(sl["b0"].unique()), np.sort(sl["x_star"].unique())
    obj = sl.pivot(index="x_star", columns="b0", values="objective").loc[xss, b0s].values
    feas = sl.pivot(index="x_star", columns="b0", values="feasible").loc[xss, b0s].values.astype(bool)
    why = sl.pivot(index="x_star", columns="b0", values="infeasible_reason").loc[xss, b0s].values
    be, xe = cell_edges(b0s), cell_edges(xss)
    fig, ax = plt.subplots(figsize=(8.5, 6.0))
    masked = np.ma.masked_where(~feas | np.isnan(obj), obj)
    mesh = ax.pcolormesh(be, xe, masked, shading="flat", cmap="viridis")
    if masked.count():
        fig.colorbar(mesh, ax=ax, label=f"worst-case {label}, {unit}")
    used = set()
    for i in range(len(xss)):
        for j in range(len(b0s)):
            if feas[i, j]:
                continue
            reasons = [r for r in why[i, j].split("; ") if r]
            hatch = "".join(HATCHES.get(r, "++") for r in reasons)
            used.update(reasons)
            ax.add_patch(Rectangle((be[j], xe[i]), be[j + 1] - be[j], xe[i + 1] - xe[i], facecolor="lightgrey",
                                   edgecolor="dimgrey", hatch=hatch, lw=0.0))
    # The designs actually run (the cells are only their neighbourhoods).
    gb, gx = np.meshgrid(b0s, xss)
    ax.plot(gb.ravel(), gx.ravel(), ".", color="black", ms=2.5)
    handles = [Patch(facecolor="lightgrey", edgecolor="dimgrey", hatch=HATCHES.get(r, "++"), label=f"infeasible: {r}")
               for r in sorted(used)]
    if best is not None:
        handles += ax.plot(best["b0"], best["x_star"], marker="*", ls="none", color="white", markeredgecolor="black",
                           markersize=18, label=f"optimum: b0 {best['b0']:.4g} N, x_star {best['x_star']:.3g} m, "
                                                f"{best['objective']:.4g} {unit}")
    base_b0, base_xs = q.base["b0"], q.base["x_star"]
    if be[0] <= base_b0 <= be[-1] and xe[0] <= base_xs <= xe[-1]:
        handles += ax.plot(base_b0, base_xs, marker="o", ls="none", color="orange", markeredgecolor="black",
                           label="scaled paper design")
    ax.set_xlim(be[0], be[-1])
    ax.set_ylim(xe[0], xe[-1])
    ax.set_xlabel("b0, N (friction scale)")
    ax.set_ylabel("x_star, m (end of the friction ramp)")
    title = (f"{a.mass:g} kg, {len(q.cases)} case(s) ({q.cases[0][0]['case']}"
             + (f" .. {q.cases[-1][0]['case']}" if len(q.cases) > 1 else "") + f"), x_max <= {q.stroke_limit:.3g} m"
             + (f", c_v = {c_v:.4g} N.s/m" if len(q.grid["c_v"]) > 1 else "")
             + ("\nno feasible design" if best is None else ""))
    ax.set_title(title, fontsize=10)
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize=8, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_montecarlo(res, summary, rho, hist_path, sens_path):
    import matplotlib

    from .studies.montecarlo import MC_METRICS

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = res["status"] == "ok"
    valid = res["valid"].astype("boolean")
    fig, axes = plt.subplots(1, len(MC_METRICS), figsize=(5.2 * len(MC_METRICS), 4.0))
    for ax, (name, unit, label) in zip(axes, MC_METRICS):
        v = res.loc[ok, name].to_numpy(dtype=float)
        bins = np.histogram_bin_edges(v, bins=80) if len(v) else 10
        inside = (valid[ok] == True).to_numpy(dtype=bool)  # noqa: E712
        ax.hist([v[inside], v[~inside]], bins=bins, stacked=True, color=["C0", "C3"],
                label=["in the valid range", f"left the valid range ({100 * summary['invalid_share']:.3g} %)"])
        for (qname, q), ls in zip(summary["metrics"][name]["quantiles"].items(), (":", "--", "-")):
            ax.axvline(q["value"], color="black", ls=ls, lw=1,
                       label=f"{qname} of the valid runs {q['value']:.4g} {unit}")
        ax.set_xlabel(f"{label}, {unit}")
        ax.set_ylabel("samples")
        ax.legend(fontsize=7)
    fig.suptitle(f"{summary['ok']:,} samples" + (f" ({summary['failed']} failed, not shown)"
                                                  if summary["failed"] else ""), fontsize=10)
    fig.tight_layout()
    fig.savefig(hist_path, dpi=110)
    plt.close(fig)

    params = list(rho)
    fig, ax = plt.subplots(figsize=(7.5, 0.6 + 0.7 * len(params) * 1.2))
    h = 0.8 / len(MC_METRICS)
    for k, (name, _, label) in enumerate(MC_METRICS):
        ax.barh(np.arange(len(params)) + (k - (len(MC_METRICS) - 1) / 2) * h,
                [rho[p][name] for p in params], height=h, label=label, color=f"C{k}")
    ax.set_yticks(np.arange(len(params)), params)
    ax.invert_yaxis()  # the parameters top down in the order given
    ax.axvline(0.0, color="black", lw=0.8)
    ax.set_xlim(-1, 1)
    ax.set_xlabel("Spearman rank correlation with the output")
    ax.set_title("Sensitivity of the design to each parameter", fontsize=10)
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(True, axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(sens_path, dpi=110)
    plt.close(fig)

