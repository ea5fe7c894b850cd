"""Run metrics for the summary and the figures: one definition of each derived quantity.

``summary.json`` (`salacia.runner.summarise`, docs/user-guide/outputs.md) and the figures of
`salacia.post.neptunus` (from ``results.nc``) both compute their derived quantities here, so
a summary value and the figure of the same name always show the same thing.

Every function is plain NumPy over whole output arrays (time first, as in
``results.nc``); nothing here is called from the time-integration right-hand side and
nothing imports the model.  SI units throughout (m, N, N m, s); a quantity that did
not occur (no contact, no load, zero moment) is NaN, or None where the summary writes
a null.
"""

from __future__ import annotations

import numpy as np

from salacia.jackhouse.linear import beta_observed  # noqa: F401  (the jack house's moment share, with the metrics)

__all__ = [
    "LOAD_SHARING_MIN_SHARE",
    "contact_episodes",
    "impact_count",
    "first_impact_time",
    "settlement_time",
    "load_sharing_floor",
    "load_sharing_spread",
    "peak_load_sharing_spread",
    "rack_phase_difference",
    "window_mask",
    "window_amplitude",
    "window_mean",
    "leg_speed",
    "rms_error",
]

#: the load-sharing spread is defined while a chord's mean pinion force exceeds this
#: share of the hanging load per pinion (during the load transfer at touchdown the mean
#: passes through zero and the ratio means nothing)
LOAD_SHARING_MIN_SHARE = 0.25


# --------------------------------------------------------------------------- seabed contact


def contact_episodes(in_contact) -> list[tuple[int, int]]:
    """Runs of True in a boolean time series, as ``(start, stop)`` sample indices.

    ``in_contact`` (n_t,) bool (e.g. ``penetration > 0``).  ``stop`` is exclusive: the
    episode covers samples ``start … stop − 1``; an episode still going on at the end
    has ``stop = n_t``.  [-]
    """
    x = np.concatenate(([False], np.asarray(in_contact, bool), [False]))
    d = np.diff(x.astype(int))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist()))


def impact_count(in_contact) -> int:
    """Number of seabed impacts [-]: contact episodes of ``in_contact`` (n_t,) bool."""
    return len(contact_episodes(in_contact))


def first_impact_time(t, in_contact) -> float | None:
    """Time of the first sample in contact [s]; None without contact.

    ``t`` (n_t,) s, ``in_contact`` (n_t,) bool.
    """
    eps = contact_episodes(in_contact)
    return float(np.asarray(t, dtype=float)[eps[0][0]]) if eps else None


def settlement_time(t, in_contact, complete: bool = True) -> float | None:
    """Start of the last contact episode [s] when it lasts to the end of a complete run.

    None when the spudcan is not in contact at the end, or the run did not finish (a
    cut-off run has not shown that the contact lasts).  ``t`` (n_t,) s, ``in_contact``
    (n_t,) bool.
    """
    eps = contact_episodes(in_contact)
    if not eps or not complete or eps[-1][1] != len(t):
        return None
    return float(np.asarray(t, dtype=float)[eps[-1][0]])


# --------------------------------------------------------------------------- jacking


def load_sharing_floor(f_hanging: float) -> float:
    """Smallest |mean pinion force| of a chord for which its spread is defined [N].

    `LOAD_SHARING_MIN_SHARE` × ``f_hanging``, the force of every pinion when the leg hangs
    in the jack house [N] (`salacia.jackhouse.linear.HangingState.F_pinion`).
    """
    return LOAD_SHARING_MIN_SHARE * float(f_hanging)


def load_sharing_spread(pinion_force, floor: float) -> np.ndarray:
    """Load-sharing spread within each chord, (max − min)/|mean| of its pinion forces [-].

    ``pinion_force`` (n_t, n_chords, n_levels, 2) N (or (n_t, n_chords, n_pinions));
    ``floor`` [N] (`load_sharing_floor`).  Returns (n_t, n_chords); NaN where the chord's
    |mean| force is not above ``floor``.
    """
    f = np.asarray(pinion_force, dtype=float)
    f = f.reshape(f.shape[0], f.shape[1], -1)
    mean = np.mean(f, axis=2)
    ok = np.abs(mean) > floor
    return np.where(ok, np.ptp(f, axis=2) / np.where(ok, np.abs(mean), 1.0), np.nan)


def peak_load_sharing_spread(pinion_force, floor: float) -> float | None:
    """Largest `load_sharing_spread` over time and chords [-]; None where it is never defined."""
    spread = load_sharing_spread(pinion_force, floor)
    return float(np.nanmax(spread)) if np.any(np.isfinite(spread)) else None


def rack_phase_difference(rack_displacement) -> np.ndarray:
    """Rack phase difference [m]: max − min over the chords of the rack displacement.

    ``rack_displacement`` (n_t, n_chords) m: each chord's vertical displacement at its
    lowest pinion level relative to the hull there (results.nc ``rack_displacement``;
    the hull's own heave, roll and pitch are no phase difference).  Returns (n_t,) m;
    docs/user-guide/outputs.md ``rack_phase_difference_max_m`` is its maximum.
    """
    w = np.asarray(rack_displacement, dtype=float)
    return np.ptp(w.reshape(w.shape[0], -1), axis=1)


# --------------------------------------------------------------------------- windows, speeds


def window_mask(t, t_start: float, t_end: float) -> np.ndarray:
    """Samples with ``t_start ≤ t ≤ t_end`` [s], (n_t,) bool."""
    t = np.asarray(t, dtype=float)
    return (t >= t_start) & (t <= t_end)


def window_amplitude(t, x, t_start: float, t_end: float) -> float:
    """Half the peak-to-peak of ``x`` (n_t,) within ``t_start ≤ t ≤ t_end`` [s], in x's unit.

    E.g. the hull heave amplitude [m] over the first or last wave period.  NaN for an
    empty window.
    """
    sel = np.asarray(x, dtype=float)[window_mask(t, t_start, t_end)]
    return 0.5 * float(np.ptp(sel)) if sel.size else float("nan")


def window_mean(t, x, t_start: float, t_end: float) -> float:
    """Mean of ``x`` (n_t,) within ``t_start ≤ t ≤ t_end`` [s], in x's unit (NaN if empty)."""
    sel = np.asarray(x, dtype=float)[window_mask(t, t_start, t_end)]
    return float(np.mean(sel)) if sel.size else float("nan")


def leg_speed(rotor_speed, r_pinion: float, n_gear: float) -> np.ndarray:
    """Leg speed from the rotors [m/s], positive lowering: r_p · mean(ω_r)/n_g.

    ``rotor_speed`` (n_t, n_machines) rad/s; ``r_pinion`` [m]; ``n_gear`` [-].  Returns (n_t,).
    """
    return r_pinion * np.mean(np.asarray(rotor_speed, dtype=float), axis=1) / n_gear


def rms_error(x, reference) -> float:
    """Root-mean-square of ``x − reference`` over all samples, in their unit."""
    return float(np.sqrt(np.mean((np.asarray(x, dtype=float) - np.asarray(reference, dtype=float)) ** 2)))
