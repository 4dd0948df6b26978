"""Design chart from the sweep (examples/sweep.rs, target/report/bench/sweep.csv):
for the x_star nearest the default 0.35 m and a handful of friction scales b0, the
lower stop x_max (stroke), the final rebound x_min (highest point after the impact)
and the peak dynamic force on the base m*a_body_peak, against the impact energy.
An engineer picks b0 from it: enough friction that the stroke fits the available
travel, not so much that the force peak or the rebound grows.

Writes target/report/bench/sweep_design.png and sweep_design.md.
Run: python benches/sweep_plot.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_scipy as bs  # noqa: E402

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    data = np.genfromtxt(bs.BENCH_DIR / "sweep.csv", delimiter=",", names=True)
    x_stars = np.unique(data["x_star_m"])
    x_star = x_stars[np.argmin(np.abs(x_stars - 0.35))]
    sel = data[data["x_star_m"] == x_star]
    b0s = np.unique(sel["b0_N"])
    picks = b0s if len(b0s) <= 6 else b0s[np.linspace(0, len(b0s) - 1, 6).round().astype(int)]
    fig, axes = plt.subplots(1, 3, figsize=(16, 5))
    rows = []
    for b0 in picks:
        s = sel[sel["b0_N"] == b0]
        s = s[np.argsort(s["energy_J"])]
        label = f"b0 = {b0:.0f} N"
        axes[0].plot(s["energy_J"], s["x_max_m"], marker=".", label=label)
        axes[1].plot(s["energy_J"], s["x_min_m"], marker=".", label=label)
        axes[2].plot(s["energy_J"], s["peak_force_N"] / 1e3, marker=".", label=label)
        for e in (s["energy_J"][0], s["energy_J"][len(s) // 2], s["energy_J"][-1]):
            r = s[s["energy_J"] == e][0]
            rows.append([f"{b0:.0f}", f"{e:.0f}", f"{r['x_max_m']:.3f}", f"{r['x_min_m']:.3f}",
                         f"{r['peak_force_N'] / 1e3:.2f}", "yes" if r["stuck"] else "no"])
    titles = ["lower stop x_max (stroke), m", "final rebound x_min (highest point), m",
              "peak dynamic force m*a_body_peak, kN"]
    for ax, title in zip(axes, titles):
        ax.set_title(title)
        ax.set_xlabel("impact energy, J")
        ax.grid(True, alpha=0.3)
    axes[0].legend()
    fig.suptitle(f"Sweep: {len(data)} scenarios (tanh spring, variable friction, x_star = {x_star:.3f} m "
                 "shown), 2 s each, tolerance 1e-6")
    fig.tight_layout()
    fig.savefig(bs.bench_dir() / "sweep_design.png", dpi=110)
    plt.close(fig)
    md = (f"x_star = {x_star:.3f} m; a few rows of the chart:\n\n"
          + bs.markdown_table(["b0, N", "energy, J", "x_max, m", "x_min, m", "peak force, kN", "stuck at 2 s"],
                              rows))
    (bs.bench_dir() / "sweep_design.md").write_text(md)
    print(md)


if __name__ == "__main__":
    main()
