"""``qzs vibration transmissibility | random``: parsing, then one call into a module.

``register(subparsers)`` adds the ``vibration`` command to qzs's parser (qzs/cli.py);
``transmissibility(...)`` and ``random(...)`` are the commands as functions.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import json
import math
import sys
import warnings
from pathlib import Path

import numpy as np

from . import plots, random as random_mod, signals, simulate, transmissibility as tr


TRANSMISSIBILITY_EXAMPLE = """example:
  qzs vibration transmissibility --freq 0.5 20 30 --amplitude 0.5 2 --sweep both
  qzs vibration transmissibility --freq 0.5 20 30 --amplitude 0.5 --set friction_model=1

Harmonic base acceleration a_base = A sin(2 pi f t) (m/s2, + down), the body at rest in
its static equilibrium at the start; N frequencies log-spaced from FMIN to FMAX. Each
frequency runs in blocks of whole periods (each >= 1 s) until a block repeats itself
period by period (a_body and x within 1e-4 of their peak and amplitude one period
earlier), at most 60 s (or 40 periods); the values are the steady block's, and the row
says steady = false when no block is. Writes transmissibility.csv and .png to --out.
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


def _common(p):
    from qzs.cli import add_common_options

    add_common_options(p)
    p.add_argument("--backend", choices=["auto", "fmpy", "batch"], default="auto",
                   help="who steps the FMU over the signal: the batch runner's native loop or fmpy's FMU2Slave "
                        "(default: auto, the batch runner when it has run_signal, else fmpy)")


def register(subparsers):
    """Add the `vibration` command (transmissibility, random) to a subparsers object."""
    vib = subparsers.add_parser("vibration", help="vibration isolation: transmissibility, random floor vibration",
                                description="example:\n  qzs vibration transmissibility --freq 0.5 20 30 --amplitude 0.5\n"
                                            "  qzs vibration random --flat 1 20 1.0 --duration 600 --seed 1\n\n"
                                            "Vibration isolation studies: transmissibility under a harmonic base, "
                                            "ISO 2631-1 values on a random floor.",
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = vib.add_subparsers(dest="vibration_command", required=True, metavar="{transmissibility,random}",
                             help="transmissibility (harmonic base) or random (a random floor)")
    t = sub.add_parser("transmissibility", help="harmonic base excitation over a frequency range",
                       description=TRANSMISSIBILITY_EXAMPLE, formatter_class=argparse.RawDescriptionHelpFormatter)
    t.add_argument("--freq", nargs=3, required=True, metavar=("FMIN", "FMAX", "N"),
                   help="frequency range in Hz and number of log-spaced frequencies (required, no default)")
    t.add_argument("--amplitude", nargs="+", type=float, required=True, metavar="A",
                   help="base acceleration amplitudes, m/s2 (required, no default)")
    t.add_argument("--sweep", choices=["up", "down", "both"], default=None,
                   help="stepped sine: each frequency starts from the previous one's end state (default: none, each frequency from rest)")
    _common(t)
    t.set_defaults(func=_transmissibility_command)
    r = sub.add_parser("random", help="random floor vibration: ISO 2631-1 a_w, VDV, SEAT",
                       description=RANDOM_EXAMPLE, formatter_class=argparse.RawDescriptionHelpFormatter)
    src = r.add_mutually_exclusive_group(required=True)
    src.add_argument("--psd", type=Path, metavar="FILE", help="CSV frequency_hz, psd ((m/s2)^2/Hz) (default: none; one of --psd, --signal, --flat)")
    src.add_argument("--signal", type=Path, metavar="FILE", help="CSV time, a_base (s, m/s2) (default: none)")
    src.add_argument("--flat", nargs=3, type=float, metavar=("FMIN", "FMAX", "RMS"),
                     help="band-limited flat PSD of that r.m.s. (Hz, Hz, m/s2) (default: none)")
    r.add_argument("--duration", type=float, required=True, metavar="S", help="record length, s (required, no default)")
    r.add_argument("--seed", type=int, default=0, metavar="N", help="seed of the synthesis (default: 0)")
    _common(r)
    r.set_defaults(func=_random_command)
    return vib


def fmu_of(args):
    """--fmu, else $QZS_FMU, else target/fmu/QzsIsolator.fmu of the checkout."""
    from qzs import fmu

    return Path(args.fmu) if args.fmu else fmu.fmu_path()


def _default_fmu(path):
    from qzs import fmu

    return Path(path) if path is not None else fmu.fmu_path()


def _report_dir():
    from qzs import fmu

    return fmu.REPORT_DIR


def out_of(args):
    """--out, else target/report/ of the checkout."""
    return Path(args.out) if args.out else _report_dir()


def parameters_of(fmu, items):
    """{name: value} of --set NAME=VALUE items, each a variable of the FMU, typed as the
    FMU declares it (Boolean: true/false/1/0, Integer, Real)."""
    names = simulate.variables(fmu)
    out = {}
    for item in items or []:
        if "=" not in item:
            raise signals.InputError(f"--set {item!r}: NAME=VALUE")
        name, text = (t.strip() for t in item.split("=", 1))
        v = names.get(name)
        if v is not None and v.causality == "input" and name in simulate.DRIVEN_INPUTS:
            raise signals.InputError(f"--set {name}: the input the vibration run drives from its floor signal")
        if v is None or v.causality not in ("parameter", "input"):
            raise signals.InputError(f"--set {name}: not a parameter of the FMU")
        if v.type == "Boolean":
            if text.lower() not in ("true", "false", "1", "0"):
                raise signals.InputError(f"--set {name}: {text!r} is not true or false")
            out[name] = text.lower() in ("true", "1")
            continue
        try:
            number = float(text)
        except ValueError:
            raise signals.InputError(f"--set {name}: {text!r} is not a number") from None
        if not math.isfinite(number):
            raise signals.InputError(f"--set {name}: {text!r} is not finite")
        if v.type in ("Integer", "Enumeration"):
            if not number.is_integer():
                raise signals.InputError(f"--set {name}: {text!r} is not an integer")
            number = int(number)
        out[name] = number
    return out


def effective(fmu, parameters):
    """The FMU's start values with `parameters` over them (for the linear reference)."""
    values = {}
    for name, v in simulate.variables(fmu).items():
        if v.start is not None and v.type == "Real" and v.causality == "parameter":
            values[name] = float(v.start)
    values.update(parameters)
    return values


def transmissibility(freq, amplitude, sweep=None, fmu=None, parameters=None,
                     out=None, backend="auto"):
    """The `transmissibility` command as a function: freq = (FMIN, FMAX, N); writes
    transmissibility.csv and .png under `out`; returns the rows. fmu: default
    qzs.fmu.fmu_path()."""
    fmu = _default_fmu(fmu)
    fmin, fmax, count = float(freq[0]), float(freq[1]), float(freq[2])
    if not count.is_integer():
        raise signals.InputError(f"--freq: N = {freq[2]} is not a whole number of frequencies")
    n = int(count)
    freqs = tr.frequencies(fmin, fmax, n)
    parameters = dict(parameters or {})
    rows = tr.run(fmu, parameters, freqs, [float(a) for a in amplitude], sweep, backend=backend)
    out = Path(out) if out is not None else _report_dir()
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "transmissibility.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(tr.COLUMNS)
        for r in rows:
            w.writerow([repr(r[c]) if isinstance(r[c], float) else
                        (str(r[c]).lower() if isinstance(r[c], bool) else r[c]) for c in tr.COLUMNS])
    params = simulate.start_values(effective(fmu, parameters))
    lf = np.geomspace(fmin, fmax, 400)
    lt, k = tr.linear_reference(params, lf)
    label = f"linear isolator, same static deflection (k = {k:.0f} N/m, c_v = {params['c_v']:g} N.s/m)"
    plots.transmissibility(rows, (lf, lt, label), out / "transmissibility.png")
    return rows


def random(duration, seed=0, psd=None, signal=None, flat=None, fmu=None, parameters=None,
           out=None, backend="auto"):
    """The `random` command as a function: writes random.json and random.png under
    `out`; returns random.json's values. fmu: default qzs.fmu.fmu_path()."""
    fmu = _default_fmu(fmu)
    values, t, a, run = random_mod.run(fmu, dict(parameters or {}), duration, seed, psd, signal, flat, backend)
    out = Path(out) if out is not None else _report_dir()
    out.mkdir(parents=True, exist_ok=True)
    # allow_nan=False: random.json is strict JSON, and no value goes out NaN unsaid (the
    # inputs that would give one, a still floor, are refused before the run)
    (out / "random.json").write_text(json.dumps(values, indent=2, allow_nan=False) + "\n")
    nperseg = random_mod.welch_settings(len(t), (len(t) - 1) / t[-1])
    plots.random_run(t, a, run["a_body"], nperseg, out / "random.png",
                     title=f"a_w body {values['a_w_body']:.3f} m/s2, SEAT {values['SEAT']:.3f}")
    return values


ERRORS = (signals.InputError, ValueError, FileNotFoundError, simulate.SimulationError)


def _fail(command, e):
    print(f"qzs vibration {command}: error: {e}", file=sys.stderr)
    return 2


def _transmissibility_command(args):
    try:
        fmu = fmu_of(args)
        out = out_of(args)
        rows = transmissibility(args.freq, args.amplitude, args.sweep, fmu, parameters_of(fmu, args.set), out,
                                args.backend)
    except ERRORS as e:
        return _fail("transmissibility", e)
    for r in rows:
        print(f"{r['direction']:>4} A={r['amplitude']:g} f={r['frequency_hz']:.4g} Hz  T_rms={r['T_rms']:.4g} "
              f"T_peak={r['T_peak']:.4g} stuck={r['stuck_share']:.3f} steady={str(r['steady']).lower()}")
    print(f"wrote {out / 'transmissibility.csv'} and transmissibility.png")
    return 0


@contextlib.contextmanager
def _input_warnings_as_lines(command):
    """While the command runs, InputWarnings are its own warning lines on stderr (the
    others shown as usual); warnings.showwarning is restored after."""
    default_show = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, signals.InputWarning):
            print(f"qzs vibration {command}: warning: {message}", file=sys.stderr)
        else:
            default_show(message, category, filename, lineno, file, line)

    warnings.showwarning = show
    try:
        yield
    finally:
        warnings.showwarning = default_show


def _random_command(args):
    flat = tuple(args.flat) if args.flat else None
    try:
        fmu = fmu_of(args)
        out = out_of(args)
        with _input_warnings_as_lines("random"):
            values = random(args.duration, args.seed, args.psd, args.signal, flat, fmu,
                            parameters_of(fmu, args.set), out, args.backend)
    except ERRORS as e:
        return _fail("random", e)
    print(json.dumps(values, indent=2))
    print(f"wrote {out / 'random.json'} and random.png")
    return 0
