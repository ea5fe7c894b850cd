#!/usr/bin/env python
"""Write ``studies/scatter_north_sea.csv``: an Hs × Tp scatter diagram of the northern North Sea.

    .venv/bin/python tools/scatter_north_sea.py [--out studies/scatter_north_sea.csv]

The cells are the probabilities of the long-term joint model of significant wave height
Hs and spectral peak period Tp of Haver & Nyhus (1986), with the parameters for the
northern North Sea as WAFO gives them (``pdfseastate.m``, its defaults; WAFO toolbox,
Lund University, after Sagli 2000, Table of "Northern North Sea"):

* Hs: lognormal for Hs <= H_c = 3.27 m, mean of ln Hs 0.836, variance of ln Hs 0.376;
  Weibull above it, scale 2.82 m, shape 1.547, location 0 (the two meet at H_c);
* ln Tp given Hs: normal, mean 1.59 + 0.42 ln(Hs + 2), variance 0.005 + 0.09 exp(-0.13 Hs^1.34).

Each cell is the model's probability of the cell, ∫ f_H(h) [Φ((ln t1 − μ(h))/σ(h)) −
Φ((ln t0 − μ(h))/σ(h))] dh over the Hs bin (Gauss-Legendre, 24 points per bin, split at
H_c), divided by the sum of the cells.  The numbers are therefore a published model of the
site's wave climate, not counts of observations: use the metocean report of the actual
site for a real operation.  tests/test_study_scatter.py checks that the shipped file is
this script's output.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "studies" / "scatter_north_sea.csv"

#: Haver & Nyhus (1986), northern North Sea, as in WAFO pdfseastate.m (defaults, def = 0)
HS_SPLIT_M = 3.27                       # H_c: lognormal below, Weibull above [m]
HS_LN_MEAN, HS_LN_VARIANCE = 0.836, 0.376
HS_WEIBULL_SCALE_M, HS_WEIBULL_SHAPE, HS_WEIBULL_LOCATION_M = 2.82, 1.547, 0.0
TP_A1, TP_A2, TP_A3 = 1.59, 0.42, 2.0            # mean of ln Tp = A1 + A2 ln(Hs + A3)
TP_B1, TP_B2, TP_B3, TP_B4 = 0.005, 0.09, 0.13, 1.34  # variance of ln Tp = B1 + B2 exp(-B3 Hs^B4)

HS_BIN_M, HS_MAX_M = 0.5, 15.0          # rows: 0-0.5, ..., 14.5-15 m
TP_BIN_S, TP_MAX_S = 1.0, 25.0          # columns: 0-1, ..., 24-25 s
GAUSS_POINTS = 24


def hs_density(h: np.ndarray) -> np.ndarray:
    """Marginal pdf of Hs [1/m] (lognormal below H_c, Weibull above)."""
    h = np.asarray(h, dtype=float)
    out = np.zeros_like(h)
    low = (h > 0.0) & (h <= HS_SPLIT_M)
    x = h[low]
    out[low] = (np.exp(-(np.log(x) - HS_LN_MEAN) ** 2 / (2.0 * HS_LN_VARIANCE))
                / (x * math.sqrt(2.0 * math.pi * HS_LN_VARIANCE)))
    high = h > HS_SPLIT_M
    z = (h[high] - HS_WEIBULL_LOCATION_M) / HS_WEIBULL_SCALE_M
    out[high] = HS_WEIBULL_SHAPE / HS_WEIBULL_SCALE_M * z ** (HS_WEIBULL_SHAPE - 1.0) * np.exp(-z ** HS_WEIBULL_SHAPE)
    return out


def ln_tp_moments(h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard deviation of ln Tp given Hs = h [-]."""
    mean = TP_A1 + TP_A2 * np.log(h + TP_A3)
    variance = TP_B1 + TP_B2 * np.exp(-TP_B3 * h ** TP_B4)
    return mean, np.sqrt(variance)


def _normal_cdf(z: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.vectorize(math.erf)(np.asarray(z) / math.sqrt(2.0)))


def cell_probabilities() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Hs bin centres [m], Tp bin centres [s], model probability per cell [-], not normalised)."""
    hs_edges = np.arange(0.0, HS_MAX_M + 1e-9, HS_BIN_M)
    tp_edges = np.arange(0.0, TP_MAX_S + 1e-9, TP_BIN_S)
    xg, wg = np.polynomial.legendre.leggauss(GAUSS_POINTS)
    with np.errstate(divide="ignore"):
        ln_tp_edges = np.log(tp_edges)  # ln 0 = -inf: the first bin starts at Tp = 0
    table = np.zeros((len(hs_edges) - 1, len(tp_edges) - 1))
    for i, (a, b) in enumerate(zip(hs_edges[:-1], hs_edges[1:])):
        parts = [(a, b)] if not a < HS_SPLIT_M < b else [(a, HS_SPLIT_M), (HS_SPLIT_M, b)]
        for lo, hi in parts:
            h = 0.5 * (hi - lo) * xg + 0.5 * (hi + lo)
            w = 0.5 * (hi - lo) * wg * hs_density(h)
            mean, sd = ln_tp_moments(h)
            cdf = _normal_cdf((ln_tp_edges[None, :] - mean[:, None]) / sd[:, None])
            table[i] += w @ np.diff(cdf, axis=1)
    return 0.5 * (hs_edges[1:] + hs_edges[:-1]), 0.5 * (tp_edges[1:] + tp_edges[:-1]), table


HEADER = """\
# Northern North Sea: Hs x Tp scatter diagram, probability of occurrence of each cell (the cells sum to 1).
# Source: the long-term joint model of significant wave height and spectral peak period of
#   S. Haver and K. A. Nyhus (1986), "A wave climate description for long term response calculations",
#   Proc. 5th OMAE, Tokyo, pp. 27-34, with the northern North Sea parameters as given in WAFO
#   (Wave Analysis for Fatigue and Oceanography, Lund University), pdfseastate.m (its defaults, after
#   G. Sagli (2000), PhD thesis, NTNU, pp. 45-47):
#   Hs lognormal for Hs <= 3.27 m (mean of ln Hs 0.836, variance 0.376), Weibull above (scale 2.82 m, shape 1.547);
#   ln Tp | Hs normal, mean 1.59 + 0.42 ln(Hs + 2), variance 0.005 + 0.09 exp(-0.13 Hs^1.34).
# Each cell is that model's probability of the cell (Hs bins 0.5 m wide, Tp bins 1 s wide, labelled by
#   their centres), normalised by the sum of the cells ({missing:.1e} of the model's probability lies outside
#   Hs 0-15 m, Tp 0-25 s).  A published model of the site's climate, not counts of observations: use the
#   metocean report of the actual site for an operation.
# Generated by: python tools/scatter_north_sea.py (do not edit; tests/test_study_scatter.py checks it)
"""


def scatter_csv() -> str:
    """The file's text (header comments, then the wide table; docs/user-guide/studies.md)."""
    hs, tp, table = cell_probabilities()
    # the model's total probability: the lognormal part up to H_c plus the Weibull part above it
    z = (math.log(HS_SPLIT_M) - HS_LN_MEAN) / math.sqrt(HS_LN_VARIANCE)
    total = 0.5 * (1.0 + math.erf(z / math.sqrt(2.0))) + math.exp(
        -(((HS_SPLIT_M - HS_WEIBULL_LOCATION_M) / HS_WEIBULL_SCALE_M) ** HS_WEIBULL_SHAPE))
    missing = max(0.0, 1.0 - table.sum() / total)
    p = table / table.sum()
    lines = [HEADER.format(missing=missing).rstrip("\n")]
    lines.append("Hs_m\\Tp_s," + ",".join(f"{t:g}" for t in tp))
    for h, row in zip(hs, p):
        lines.append(f"{h:g}," + ",".join(f"{v:.4e}" for v in row))
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(OUT), help="file to write (default studies/scatter_north_sea.csv)")
    args = parser.parse_args(argv)
    Path(args.out).write_text(scatter_csv(), encoding="utf-8")
    print(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
