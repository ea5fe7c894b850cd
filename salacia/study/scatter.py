"""Scatter diagrams: Hs × Tp occurrence tables, and the workable fraction of time of a study.

This module's one job is the scatter diagram of a workability study: `read_scatter_diagram`
reads the CSV a study names (``[study] scatterDiagram``, `salacia.study.definition`), and
`scatter_workability` weighs the study's pass/fail over Hs × Tp with it
(`salacia.study.results` puts the outcome in study.nc).

File format (docs/user-guide/studies.md, "Scatter diagram")
-----------------------------------------------------------
A wide table, the layout of published scatter diagrams, Hs bins in rows, Tp bins in
columns::

    # free text: where the numbers come from (kept in study.nc and the report)
    Hs_m\\Tp_s,0.5,1.5,2.5,...          <- Tp bin centres [s]
    0.25,0.0,1.2e-4,3.4e-3,...         <- Hs bin centre [m], then the occurrences
    0.75,...

* Lines starting with ``#`` are comments (the table's source); blank lines are skipped.
* The header's first cell is ``Hs_m\\Tp_s`` (case-insensitive): significant wave height
  in rows, spectral **peak** period in columns.  A table over the zero-crossing period
  Tz must be converted to Tp first: Tz/Tp depends on the spectrum (DNV-RP-C205 §3.5.5).
* Values are probabilities or counts (>= 0, finite); they are normalised by their sum.
* Bin centres strictly increase; a bin's edges lie midway between neighbouring centres,
  the outer edges half the neighbouring spacing beyond the end centres (a lower Hs edge
  below 0 is clamped to 0).

Assignment to the study's grid (`scatter_workability`)
------------------------------------------------------
A scatter cell (Hs bin, Tp bin) takes the study period nearest to its Tp centre (a tie:
the period of the lower allowable Hs); a Tp centre more than half the neighbouring
spacing outside the studied periods is *not assessed*.  Along Hs the cell counts at its
**upper** edge (conservative: every sea state in the bin is at or below the height
checked): it is *workable* when its upper edge is at or below the allowable Hs at that
period (`salacia.study.results.workability`: every studied height up to it passes, all
seeds), *not workable* when a studied height at that period failed (the edge is above
the allowable Hs, or the lowest studied height failed), and *not assessed* otherwise
(above the studied heights with every one passing, or cases that have not run).  The
workable fraction of time is the sum of the occurrence of the workable cells; the
not-assessed fraction says how much of the table the study does not cover.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["ScatterDiagram", "ScatterDiagramError", "read_scatter_diagram", "bin_edges",
           "scatter_workability", "CELL_WORKABLE", "CELL_NOT_WORKABLE"]

HEADER_CORNER = "hs_m\\tp_s"
#: `scatter_workability` cell states (NaN: not assessed)
CELL_WORKABLE, CELL_NOT_WORKABLE = 1.0, 0.0


class ScatterDiagramError(ValueError):
    """A scatter diagram file that cannot be used; names the file and, where known, the line."""

    def __init__(self, path, line: int | None, message: str):
        where = f"{path}, line {line}" if line is not None else str(path)
        super().__init__(f"{where}: {message}")


@dataclass(frozen=True)
class ScatterDiagram:
    """An Hs × Tp occurrence table (SI units).

    Attributes
    ----------
    hs_m : (n_h,) Hs bin centres [m]; tp_s : (n_t,) Tp bin centres [s].
    probability : (n_h, n_t) occurrence per cell, normalised to sum 1 [-].
    total : sum of the values as given (1 for probabilities, the count for counts).
    source : the file's comment lines (where the numbers come from).
    path : the file read.
    """

    hs_m: np.ndarray
    tp_s: np.ndarray
    probability: np.ndarray
    total: float
    source: str
    path: str

    @property
    def hs_edges_m(self) -> np.ndarray:
        """(n_h + 1,) Hs bin edges [m] (`bin_edges`, lower edge >= 0)."""
        return bin_edges(self.hs_m, clamp_zero=True)

    @property
    def tp_edges_s(self) -> np.ndarray:
        """(n_t + 1,) Tp bin edges [s]."""
        return bin_edges(self.tp_s, clamp_zero=True)


def bin_edges(centres, clamp_zero: bool = False) -> np.ndarray:
    """Edges of bins around ``centres``: midway between neighbours, the outer ones half the
    neighbouring spacing beyond the end centres (a single bin: ±0.5); >= 0 with ``clamp_zero``."""
    c = np.asarray(centres, dtype=float)
    if c.size == 1:
        edges = np.array([c[0] - 0.5, c[0] + 0.5])
    else:
        mid = 0.5 * (c[1:] + c[:-1])
        edges = np.concatenate(([c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]))
    return np.maximum(edges, 0.0) if clamp_zero else edges


def _number(text: str, path, line: int, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ScatterDiagramError(path, line, f"{what} {text.strip()!r} is not a number") from None
    if not math.isfinite(value):
        raise ScatterDiagramError(path, line, f"{what} {text.strip()!r} is not finite")
    return value


def _increasing(values, path, line: int, what: str) -> None:
    if len(values) and values[0] < 0.0:
        raise ScatterDiagramError(path, line, f"{what} {values[0]:g} is negative")
    bad = [i for i in range(1, len(values)) if values[i] <= values[i - 1]]
    if bad:
        i = bad[0]
        raise ScatterDiagramError(path, line, f"{what} must strictly increase ({values[i - 1]:g} then "
                                  f"{values[i]:g})")


def read_scatter_diagram(path) -> ScatterDiagram:
    """Read and validate a scatter diagram CSV (the module's file format).

    Raises
    ------
    ScatterDiagramError
        Missing file, no header, a header other than ``Hs_m\\Tp_s,...``, a row of the wrong
        length, a value that is not a finite number or is negative, bin centres that do not
        strictly increase, no rows, or a table that sums to zero; the message names the
        file and line.
    """
    path = Path(path)
    if not path.is_file():
        raise ScatterDiagramError(path, None, "scatter diagram file not found")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ScatterDiagramError(path, None, f"not UTF-8 text ({exc.reason})") from None
    comments, header, header_line, rows = [], None, None, []
    for number, raw in enumerate(text.splitlines(), start=1):
        stripped = raw.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            comments.append(stripped[1:].strip())
            continue
        cells = next(csv.reader([stripped]))
        if header is None:
            header, header_line = cells, number
            continue
        rows.append((number, cells))
    if header is None:
        raise ScatterDiagramError(path, None, "no header row 'Hs_m\\Tp_s,<Tp bin centres in s>'")
    if header[0].strip().lower() != HEADER_CORNER:
        raise ScatterDiagramError(path, header_line, f"header starts with {header[0].strip()!r}; expected "
                                  "'Hs_m\\Tp_s' (Hs [m] in rows, peak period Tp [s] in columns)")
    if len(header) < 2:
        raise ScatterDiagramError(path, header_line, "header has no Tp bin centres")
    tp = [_number(c, path, header_line, "Tp bin centre") for c in header[1:]]
    _increasing(tp, path, header_line, "Tp bin centres")
    if not rows:
        raise ScatterDiagramError(path, None, "no Hs rows below the header")
    hs, values = [], []
    for number, cells in rows:
        if len(cells) != len(header):
            raise ScatterDiagramError(path, number, f"{len(cells)} cells; the header has {len(header)} "
                                      f"(an Hs bin centre and {len(tp)} occurrences)")
        hs.append(_number(cells[0], path, number, "Hs bin centre"))
        row = [_number(c, path, number, "occurrence") for c in cells[1:]]
        negative = [v for v in row if v < 0.0]
        if negative:
            raise ScatterDiagramError(path, number, f"occurrence {negative[0]:g} is negative")
        values.append(row)
    _increasing(hs, path, rows[0][0], "Hs bin centres")
    table = np.array(values, dtype=float)
    total = float(table.sum())
    if not total > 0.0:
        raise ScatterDiagramError(path, None, "every occurrence is 0")
    return ScatterDiagram(hs_m=np.array(hs), tp_s=np.array(tp), probability=table / total, total=total,
                          source="\n".join(comments), path=str(path))


def _nearest_period(tp_cell: float, periods: np.ndarray, allowable: np.ndarray) -> int | None:
    """Index of the studied period nearest to ``tp_cell`` (tie: the lower allowable Hs, NaN
    lowest), or None when ``tp_cell`` lies beyond half the end spacing of the studied periods."""
    edges = bin_edges(periods)
    if tp_cell < edges[0] or tp_cell > edges[-1]:
        return None
    dist = np.abs(periods - tp_cell)
    near = np.flatnonzero(np.isclose(dist, dist.min(), rtol=0.0, atol=1e-9))
    if near.size == 1:
        return int(near[0])
    key = np.where(np.isfinite(allowable[near]), allowable[near], -np.inf)
    return int(near[np.argmin(key)])


def scatter_workability(scatter: ScatterDiagram, heights: np.ndarray, periods: np.ndarray,
                        passed: np.ndarray, allowable: np.ndarray) -> tuple[np.ndarray, dict]:
    """Cell states and fractions of time for one sea-state grid (the module's assignment rule).

    Parameters
    ----------
    scatter : the occurrence table.
    heights : (n_h,) studied Hs [m], ascending; periods : (n_p,) studied Tp [s], ascending.
    passed : (n_h, n_p) pass over the studied grid (1, 0, NaN not run), seeds reduced.
    allowable : (n_p,) allowable Hs per period [m] (`salacia.study.results.workability`).

    Returns
    -------
    state : (n_hs, n_tp) per scatter cell `CELL_WORKABLE`, `CELL_NOT_WORKABLE` or NaN (not assessed).
    fractions : ``workable``, ``not_workable``, ``not_assessed`` fractions of time [-] (sum 1).
    """
    heights = np.asarray(heights, dtype=float)
    periods = np.asarray(periods, dtype=float)
    passed = np.asarray(passed, dtype=float)
    allowable = np.asarray(allowable, dtype=float)
    # per period: whether a failure is known (the ascending scan met a failure before a not-run case)
    failure_known = np.zeros(len(periods), dtype=bool)
    for j in range(len(periods)):
        for v in passed[:, j]:
            if v == 0.0:
                failure_known[j] = True
                break
            if v != 1.0:
                break
    upper = scatter.hs_edges_m[1:]
    state = np.full(scatter.probability.shape, np.nan)
    for k, tp in enumerate(scatter.tp_s):
        j = _nearest_period(float(tp), periods, allowable)
        if j is None:
            continue
        for i, h_upper in enumerate(upper):
            if math.isfinite(allowable[j]) and h_upper <= allowable[j] + 1e-9:
                state[i, k] = CELL_WORKABLE
            elif failure_known[j]:
                state[i, k] = CELL_NOT_WORKABLE
    p = scatter.probability
    fractions = {"workable": float(p[state == CELL_WORKABLE].sum()),
                 "not_workable": float(p[state == CELL_NOT_WORKABLE].sum()),
                 "not_assessed": float(p[np.isnan(state)].sum())}
    return state, fractions
