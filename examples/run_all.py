"""Run every scenario of the harness and print the paper case-2 table.

Run (after ./build-fmu): python examples/run_all.py
Writes target/report/*.md, *.csv, *.png and target/report/index.md.
"""

from __future__ import annotations

import sys
import time

from qzs import fmu as H

SCENARIOS = ["paper_case2", "paper_case1", "energy_series", "half_sine_shock",
             "qzs_vs_linear", "model_exchange", "coupling_demo", "input_interpolation"]


def main():
    print(f"FMU: {H.require_fmu()}")
    results = {}
    for name in SCENARIOS:
        t0 = time.perf_counter()
        module = __import__(name)
        results[name] = module.main()
        print(f"  {name:<16} done in {time.perf_counter() - t0:5.1f} s "
              f"-> {H.report_dir() / (name + '.md')}")

    c2 = results["paper_case2"]
    print("\nPaper case 2 (SPEC section 4; FMU defaults: variable friction, 2000 J):\n")
    print(c2["table"])
    c1 = results["paper_case1"]
    print("\nPaper case 1 (constant friction, x0 = 0, b0 = 2805.57 N):\n")
    print(c1["table"])

    index = ["# QzsIsolator report", ""]
    for name in SCENARIOS:
        index.append(f"- [{name}]({name}.md)")
    (H.report_dir() / "index.md").write_text("\n".join(index) + "\n")
    print(f"\nReport: {H.report_dir() / 'index.md'}")
    return results


if __name__ == "__main__":
    try:
        main()
    except H.FmuMissing as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
