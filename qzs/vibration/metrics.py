"""ISO 2631-1 values of an acceleration time history sampled at a uniform rate.

- ``rms``: unweighted root mean square;
- ``a_w``: the Wk-weighted r.m.s. acceleration (ISO 2631-1 6.4.2, eq. 1);
- ``vdv``: the fourth-power vibration dose value, (integral of a_w(t)^4 dt)^(1/4),
  m/s^1.75 (ISO 2631-1 6.3.2, eq. 5);
- ``crest_factor``: max |a_w(t)| / a_w (ISO 2631-1 6.2.1);
- ``seat``: the seat effective amplitude transmissibility, a_w on the body over a_w on
  the base.
All over the whole record, start included.
"""

from __future__ import annotations

import math

import numpy as np

from . import weighting


def rms(a):
    a = np.asarray(a, dtype=float)
    return float(np.sqrt(np.mean(a * a)))


def weighted(a, fs):
    """The Wk-weighted time history (weighting.weigh)."""
    return weighting.weigh(a, fs)


def vdv_of_weighted(aw, fs):
    """VDV of an already weighted time history."""
    aw = np.asarray(aw, dtype=float)
    return float(np.sum(aw ** 4) / fs) ** 0.25


def crest_of_weighted(aw):
    """Crest factor of an already weighted time history (NaN when it is zero)."""
    aw = np.asarray(aw, dtype=float)
    value = rms(aw)
    return float(np.max(np.abs(aw)) / value) if value > 0 else math.nan


def a_w(a, fs):
    return rms(weighted(a, fs))


def vdv(a, fs):
    return vdv_of_weighted(weighted(a, fs), fs)


def crest_factor(a, fs):
    return crest_of_weighted(weighted(a, fs))


def seat(a_body, a_base, fs):
    """SEAT: a_w of the body over a_w of the base (NaN when the base's is zero)."""
    base = a_w(a_base, fs)
    return a_w(a_body, fs) / base if base > 0 else math.nan


def summary(a_base, a_body, fs):
    """The ISO 2631-1 values of a base/body pair (random.json's acceleration fields)."""
    base_w, body_w = weighted(a_base, fs), weighted(a_body, fs)
    aw_base, aw_body = rms(base_w), rms(body_w)
    return dict(
        a_w_base=aw_base,
        a_w_body=aw_body,
        SEAT=aw_body / aw_base if aw_base > 0 else math.nan,
        VDV_base=vdv_of_weighted(base_w, fs),
        VDV_body=vdv_of_weighted(body_w, fs),
        crest_factor_body=crest_of_weighted(body_w),
        rms_base=rms(a_base),
        rms_body=rms(a_body),
    )
