"""The vibration tools' figures (matplotlib, Agg)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy import signal as sps  # noqa: E402


def _transmissibility_curve(ax, pts, style, label, marker_size, **line):
    """One T_rms curve over the frequencies of `pts` (rows of one amplitude), filled
    markers where the steady-state criterion was met, hollow ones where it was not."""
    pts = sorted(pts, key=lambda r: r["frequency_hz"])
    f = np.array([r["frequency_hz"] for r in pts])
    t = np.array([r["T_rms"] for r in pts])
    steady = np.array([r["steady"] for r in pts])
    curve, = ax.loglog(f, t, style, label=label, **line)
    ax.loglog(f[steady], t[steady], "o", color=curve.get_color(), ms=marker_size)
    if (~steady).any():
        ax.loglog(f[~steady], t[~steady], "o", mfc="none", color=curve.get_color(), ms=marker_size + 3)


def _finish_transmissibility(fig, ax, title, path, legend_size, dpi):
    """The axes, labels and legend every transmissibility plot shares; saves it."""
    ax.axhline(1.0, color="0.6", lw=0.8)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("T_rms = rms(a_body) / rms(a_base)")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=legend_size)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def transmissibility(rows, linear, path, title="Transmissibility"):
    """T_rms against frequency, log-log, one curve per (amplitude, direction); hollow
    markers where the steady-state criterion was not met; the linear isolator's |T|."""
    fig, ax = plt.subplots(figsize=(8, 5.5))
    curves = {}
    for r in rows:
        curves.setdefault((r["amplitude"], r["direction"]), []).append(r)
    for (amp, direction), pts in curves.items():
        label = f"A = {amp:g} m/s2" + ("" if direction == "none" else f", sweep {direction}")
        _transmissibility_curve(ax, pts, "-", label, 4)
    if linear is not None:
        lf, lt, label = linear
        ax.loglog(lf, lt, "k--", lw=1, label=label)
    if any(not r["steady"] for r in rows):
        ax.plot([], [], "ko", mfc="none", label="not steady (criterion not met)")
    _finish_transmissibility(fig, ax, title, path, legend_size=8, dpi=120)


def random_run(t, a_base, a_body, nperseg, path, title="Random base vibration", stretch=10.0):
    """Welch PSDs of a_base and a_body, their ratio sqrt(S_body / S_base), and the last
    `stretch` seconds of both time histories."""
    fs = (len(t) - 1) / (t[-1] - t[0])
    f, s_base = sps.welch(a_base, fs=fs, nperseg=nperseg)
    _, s_body = sps.welch(a_body, fs=fs, nperseg=nperseg)
    fig, (ax1, ax2, ax3) = plt.subplots(3, 1, figsize=(8, 9))
    keep = f > 0
    ax1.loglog(f[keep], s_base[keep], label="a_base")
    ax1.loglog(f[keep], s_body[keep], label="a_body")
    top = max(np.max(s_base[keep]), np.max(s_body[keep]))
    ax1.set_ylim(top * 1e-9, top * 3)
    ax1.set_ylabel("PSD [(m/s2)^2/Hz]")
    ax1.set_title(title)
    ax1.legend()
    ax1.grid(True, which="both", alpha=0.3)
    # the ratio where the base has power (within 1e-2 of its PSD's peak), not in its empty tails,
    # where Welch leakage divided by almost nothing means nothing
    band = keep & (s_base > 1e-2 * np.max(s_base))
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.sqrt(s_body / s_base)
    ax2.loglog(f[band], ratio[band])
    ax2.axhline(1.0, color="0.6", lw=0.8)
    ax2.set_ylabel("sqrt(S_body / S_base), where the base has power")
    ax2.set_xlabel("frequency [Hz]")
    ax2.grid(True, which="both", alpha=0.3)
    ax1.set_xlim(ax2.get_xlim())
    show = t >= t[-1] - stretch
    ax3.plot(t[show], a_base[show], lw=0.7, label="a_base")
    ax3.plot(t[show], a_body[show], lw=0.9, label="a_body")
    ax3.set_xlabel("t [s]")
    ax3.set_ylabel("acceleration [m/s2], + down")
    ax3.legend()
    ax3.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def pareto(table, x, y, path, marked=None, title="Pareto front"):
    """Every feasible design (grey) and the front (line), the marked design a star."""
    fig, ax = plt.subplots(figsize=(7, 5))
    front = table[table["pareto"]].sort_values(x)
    ax.plot(table[x], table[y], ".", color="0.7", label="feasible designs")
    ax.plot(front[x], front[y], "o-", color="C0", label="Pareto front")
    if marked is not None:
        mx, my, label = marked
        ax.plot([mx], [my], "*", color="C3", ms=14, label=label, zorder=5)
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    # below the axes: a cloud of designs leaves no free corner, and the mark must show
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=1)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def transmissibility_models(curves, linear, path, title):
    """Several transmissibility tables on one log-log plot: curves = [(label, rows)], one
    line per (label, amplitude); hollow markers where not steady; the linear isolator."""
    fig, ax = plt.subplots(figsize=(8.5, 5.5))
    styles = ["-", "--", ":", "-."]
    for k, (label, rows) in enumerate(curves):
        amps = sorted({r["amplitude"] for r in rows})
        for j, amp in enumerate(amps):
            pts = [r for r in rows if r["amplitude"] == amp]
            _transmissibility_curve(ax, pts, styles[j % len(styles)], f"{label}, A = {amp:g} m/s2", 3,
                                    color=f"C{k}")
    if linear is not None:
        lf, lt, label = linear
        ax.loglog(lf, lt, "k-", lw=0.8, alpha=0.6, label=label)
    ax.plot([], [], "ko", mfc="none", label="hollow: not steady (reported, not converged)")
    ax.set_ylim(5e-3, 60)
    _finish_transmissibility(fig, ax, title, path, legend_size=7, dpi=110)
