"""``qzs vibration transmissibility | random``: parsing, then one call into a module.

Also runnable alone: ``python -m qzs.vibration.cli vibration ...``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

from . import plots, random as random_mod, signals, simulate, transmissibility as tr

DEFAULT_OUT = Path("target") / "report"

TRANSMISSIBILITY_EXAMPLE = """example:
  qzs vibration transmissibility --freq 0.5 20 30 --amplitude 0.5 2 --sweep both
  qzs vibration transmissibility --freq 0.5 20 30 --amplitude 0.5 --set friction_model=1

Harmonic base acceleration a_base = A sin(2 pi f t) (m/s2, + down), the body at rest in
its static equilibrium at the start; N frequencies log-spaced from FMIN to FMAX. Each
frequency runs until two consecutive blocks of whole periods (each >= 1 s) agree to 1e-4
in rms and peak of a_body and the extremes of x (at most 60 s, or 40 periods); the row
says steady = false when they never do. Writes transmissibility.csv and .png to --out.
"""

RANDOM_EXAMPLE = """example:
  qzs vibration random --flat 1 20 1.0 --duration 600 --seed 1
  qzs vibration random --psd floor_psd.csv --duration 300 --seed 7
  qzs vibration random --signal measured.csv --duration 120

--psd FILE: CSV 'frequency_hz, psd', one-sided PSD of a_base in (m/s2)^2/Hz; --signal
FILE: CSV 'time, a_base' (uniformly sampled, m/s2, + down); --flat FMIN FMAX RMS: a
band-limited flat PSD of that r.m.s. A PSD is synthesised (random phases, seeded) at
1 kHz. The FMU gets the record with interpolated inputs; ISO 2631-1 Wk values over the
whole record go to random.json, the Welch PSDs and a stretch of the time histories to
random.png, in --out.
"""


def parse_set(text):
    """NAME=VALUE of --set: a number, or true/false."""
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"--set wants NAME=VALUE, got {text!r}")
    name, value = (s.strip() for s in text.split("=", 1))
    low = value.lower()
    if low in ("true", "false"):
        return name, low == "true"
    try:
        number = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--set {name}: {value!r} is not a number or true/false") from None
    if not math.isfinite(number):
        raise argparse.ArgumentTypeError(f"--set {name}: {value!r} is not finite")
    return name, int(number) if number.is_integer() and "." not in value and "e" not in low else number


def _common(p):
    p.add_argument("--fmu", type=Path, default=simulate.DEFAULT_FMU,
                   help="the FMU (default: %(default)s)")
    p.add_argument("--set", dest="sets", type=parse_set, action="append", default=[], metavar="NAME=VALUE",
                   help="an FMU parameter, repeatable (e.g. --set friction_model=1)")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output directory (default: %(default)s)")
    p.add_argument("--backend", choices=["auto", "fmpy", "batch"], default="auto",
                   help="who steps the FMU: the batch runner or fmpy (default: batch when available)")


def register(subparsers):
    """Add the `vibration` command (transmissibility, random) to a subparsers object."""
    vib = subparsers.add_parser("vibration", help="vibration isolation: transmissibility, random floor vibration",
                                description="Vibration isolation studies (ISO 2631-1 values).",
                                epilog="example:\n  qzs vibration transmissibility --freq 0.5 20 30 --amplitude 0.5\n"
                                       "  qzs vibration random --flat 1 20 1.0 --duration 600 --seed 1",
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = vib.add_subparsers(dest="vibration_command", required=True, metavar="{transmissibility,random}")
    t = sub.add_parser("transmissibility", help="harmonic base excitation over a frequency range",
                       description=TRANSMISSIBILITY_EXAMPLE, formatter_class=argparse.RawDescriptionHelpFormatter)
    t.add_argument("--freq", nargs=3, required=True, metavar=("FMIN", "FMAX", "N"),
                   help="frequency range in Hz and number of log-spaced frequencies")
    t.add_argument("--amplitude", nargs="+", type=float, required=True, metavar="A",
                   help="base acceleration amplitudes, m/s2")
    t.add_argument("--sweep", choices=["up", "down", "both"], default=None,
                   help="stepped sine: each frequency starts from the previous one's end state")
    _common(t)
    t.set_defaults(func=_transmissibility_command)
    r = sub.add_parser("random", help="random floor vibration: ISO 2631-1 a_w, VDV, SEAT",
                       description=RANDOM_EXAMPLE, formatter_class=argparse.RawDescriptionHelpFormatter)
    src = r.add_mutually_exclusive_group(required=True)
    src.add_argument("--psd", type=Path, metavar="FILE", help="CSV frequency_hz, psd ((m/s2)^2/Hz)")
    src.add_argument("--signal", type=Path, metavar="FILE", help="CSV time, a_base (s, m/s2)")
    src.add_argument("--flat", nargs=3, type=float, metavar=("FMIN", "FMAX", "RMS"),
                     help="band-limited flat PSD of that r.m.s. (Hz, Hz, m/s2)")
    r.add_argument("--duration", type=float, required=True, metavar="S", help="record length, s")
    r.add_argument("--seed", type=int, default=0, metavar="N", help="seed of the synthesis (default 0)")
    _common(r)
    r.set_defaults(func=_random_command)
    return vib


def parameters_of(fmu, sets):
    """{name: value} of the --set pairs, each checked against the FMU's variables."""
    names = simulate.variables(fmu)
    out = {}
    for name, value in sets:
        if name not in names:
            raise signals.InputError(f"--set {name}: the FMU has no variable of that name")
        out[name] = value
    return out


def effective(fmu, parameters):
    """The FMU's start values with `parameters` over them (for the linear reference)."""
    values = {}
    for name, v in simulate.variables(fmu).items():
        if v.start is not None and v.type == "Real":
            values[name] = float(v.start)
    values.update(parameters)
    return values


def transmissibility(freq, amplitude, sweep=None, fmu=simulate.DEFAULT_FMU, parameters=None,
                     out=DEFAULT_OUT):
    """The `transmissibility` command as a function: freq = (FMIN, FMAX, N); writes
    transmissibility.csv and .png under `out`; returns the rows."""
    fmin, fmax, n = float(freq[0]), float(freq[1]), int(float(freq[2]))
    freqs = tr.frequencies(fmin, fmax, n)
    parameters = dict(parameters or {})
    rows = tr.run(fmu, parameters, freqs, [float(a) for a in amplitude], sweep)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "transmissibility.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(tr.COLUMNS)
        for r in rows:
            w.writerow([repr(r[c]) if isinstance(r[c], float) else
                        (str(r[c]).lower() if isinstance(r[c], bool) else r[c]) for c in tr.COLUMNS])
    params = simulate.start_values(effective(fmu, parameters))
    import numpy as np

    lf = np.geomspace(fmin, fmax, 400)
    lt, k = tr.linear_reference(params, lf)
    label = f"linear isolator, same static deflection (k = {k:.0f} N/m, c_v = {params['c_v']:g} N.s/m)"
    plots.transmissibility(rows, (lf, lt, label), out / "transmissibility.png")
    return rows


def random(duration, seed=0, psd=None, signal=None, flat=None, fmu=simulate.DEFAULT_FMU, parameters=None,
           out=DEFAULT_OUT, backend="auto"):
    """The `random` command as a function: writes random.json and random.png under
    `out`; returns random.json's values."""
    values, t, a, run = random_mod.run(fmu, dict(parameters or {}), duration, seed, psd, signal, flat, backend)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "random.json").write_text(json.dumps(values, indent=2) + "\n")
    nperseg = random_mod.welch_settings(len(t), (len(t) - 1) / t[-1])
    plots.random_run(t, a, run["a_body"], nperseg, out / "random.png",
                     title=f"a_w body {values['a_w_body']:.3f} m/s2, SEAT {values['SEAT']:.3f}")
    return values


def _transmissibility_command(args):
    rows = transmissibility(args.freq, args.amplitude, args.sweep, args.fmu, parameters_of(args.fmu, args.sets),
                            args.out)
    for r in rows:
        print(f"{r['direction']:>4} A={r['amplitude']:g} f={r['frequency_hz']:.4g} Hz  T_rms={r['T_rms']:.4g} "
              f"T_peak={r['T_peak']:.4g} stuck={r['stuck_share']:.3f} steady={str(r['steady']).lower()}")
    print(f"wrote {Path(args.out) / 'transmissibility.csv'} and .png")


def _random_command(args):
    flat = tuple(args.flat) if args.flat else None
    values = random(args.duration, args.seed, args.psd, args.signal, flat, args.fmu,
                    parameters_of(args.fmu, args.sets), args.out, args.backend)
    print(json.dumps(values, indent=2))
    print(f"wrote {Path(args.out) / 'random.json'} and random.png")


def main(argv=None):
    parser = argparse.ArgumentParser(prog="qzs")
    sub = parser.add_subparsers(dest="command", required=True)
    register(sub)
    args = parser.parse_args(argv)
    try:
        args.func(args)
    except (signals.InputError, ValueError, FileNotFoundError, simulate.SimulationError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
