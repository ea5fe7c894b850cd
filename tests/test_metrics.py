"""salacia.post.metrics: the one definition of each derived quantity of summary.json and the
figures, against hand-computable references."""

from __future__ import annotations

import math

import numpy as np
import pytest

from salacia.post import metrics
from salacia.io.results import RUN_SERIES


# --------------------------------------------------------------------------- seabed contact


def test_contact_episodes_of_a_known_series():
    contact = [False, True, True, False, True, False, False, True, True]
    assert metrics.contact_episodes(contact) == [(1, 3), (4, 5), (7, 9)]  # stop exclusive
    assert metrics.impact_count(contact) == 3
    t = 0.5 * np.arange(len(contact))
    assert metrics.first_impact_time(t, contact) == 0.5
    # the last episode lasts to the end: settled at its start, in a complete run only
    assert metrics.settlement_time(t, contact, complete=True) == 3.5
    assert metrics.settlement_time(t, contact, complete=False) is None
    assert metrics.settlement_time(t[:-2], contact[:-2], complete=True) is None  # lifted off again


def test_no_contact_gives_no_episode():
    contact = np.zeros(5, bool)
    t = np.arange(5.0)
    assert metrics.contact_episodes(contact) == []
    assert metrics.impact_count(contact) == 0
    assert metrics.first_impact_time(t, contact) is None
    assert metrics.settlement_time(t, contact) is None
    assert metrics.contact_episodes(np.ones(3, bool)) == [(0, 3)]  # in contact throughout


# --------------------------------------------------------------------------- β


def test_beta_of_a_proportional_split_is_exact():
    m = np.random.default_rng(3).normal(size=(40, 2)) * 1e7
    assert metrics.beta_observed(0.7 * m, 0.3 * m) == pytest.approx(0.7, rel=1e-14)


def test_beta_is_weighted_by_the_moment():
    # instant 1: |m_t| = 10, all jacking (share 1); instant 2: |m_t| = 1, all guides (share 0)
    m_j = np.array([[10.0, 0.0], [0.0, 0.0]])
    m_g = np.array([[0.0, 0.0], [0.0, 1.0]])
    assert metrics.beta_observed(m_j, m_g) == pytest.approx(100.0 / 101.0, rel=1e-15)
    # one instant (2,): the share along that moment, m_j·m_t/|m_t|²
    m_j1, m_g1 = np.array([3.0, 1.0]), np.array([1.0, 1.0])
    assert metrics.beta_observed(m_j1, m_g1) == pytest.approx((3 * 4 + 1 * 2) / (16 + 4), rel=1e-15)
    assert math.isnan(metrics.beta_observed(np.zeros((3, 2)), np.zeros((3, 2))))


# --------------------------------------------------------------------------- load sharing


def test_spread_of_equal_forces_is_zero():
    f = np.full((5, 3, 3, 2), 4.0e5)
    spread = metrics.load_sharing_spread(f, metrics.load_sharing_floor(4.0e5))
    assert spread.shape == (5, 3)
    np.testing.assert_array_equal(spread, 0.0)


def test_spread_of_known_forces_and_its_floor():
    f = np.empty((3, 3, 2, 2))
    f[:, 0] = [[1.0, 2.0], [3.0, 6.0]]       # mean 3, max − min 5: 5/3
    f[:, 1] = [[-1.0, -1.0], [-1.0, -5.0]]   # mean −2: |mean| used, 4/2
    f[:, 2] = [[0.5, -0.5], [0.5, 0.5]]      # mean 0.25, not above the floor: NaN
    f[1:] *= 100.0                           # later instants: all chords well loaded
    assert metrics.load_sharing_floor(1.0) == metrics.LOAD_SHARING_MIN_SHARE == 0.25
    spread = metrics.load_sharing_spread(f, 0.25)
    np.testing.assert_allclose(spread[0, :2], [5.0 / 3.0, 2.0], rtol=1e-15)
    assert np.isnan(spread[0, 2])            # |mean| = floor exactly: not above it
    np.testing.assert_allclose(spread[1:, 2], 4.0, rtol=1e-15)
    assert metrics.peak_load_sharing_spread(f, 0.25) == pytest.approx(4.0, rel=1e-15)
    assert metrics.peak_load_sharing_spread(f, 1e9) is None  # never defined


# --------------------------------------------------------------------------- rack phase


def test_rack_phase_of_a_rigid_heave_is_zero():
    w = np.linspace(-1.0, 0.5, 7)[:, None] * np.ones((1, 3))  # every chord alike
    np.testing.assert_array_equal(metrics.rack_phase_difference(w), 0.0)


def test_rack_phase_of_known_displacements():
    w = np.array([[0.0, 0.1, -0.2], [1.0, 1.0, 1.003]])
    np.testing.assert_allclose(metrics.rack_phase_difference(w), [0.3, 0.003], rtol=1e-12)


def test_results_carry_the_rack_displacement():
    s = RUN_SERIES["rack_displacement"]
    assert s.dims == ("chord",) and s.units == "m"


# --------------------------------------------------------------------------- windows, speeds


def test_window_amplitude_and_mean():
    t = np.arange(9.0)
    x = np.array([0.0, 1.0, 0.0, -1.0, 0.0, 2.0, 0.0, -2.0, 0.0])
    assert metrics.window_amplitude(t, x, 0.0, 4.0) == 1.0       # first period: ±1
    assert metrics.window_amplitude(t, x, 4.0, 8.0) == 2.0       # last period: ±2
    assert metrics.window_amplitude(t, x, 0.0, 1.0) == 0.5       # ends included
    assert metrics.window_mean(t, x + 3.0, 4.0, 8.0) == 3.0
    assert math.isnan(metrics.window_amplitude(t, x, 20.0, 30.0))


def test_leg_speed_and_its_rms_error():
    omega = np.array([[100.0, 300.0], [200.0, 200.0]])  # rad/s, two machines
    v = metrics.leg_speed(omega, 0.35, 3250.0)
    np.testing.assert_allclose(v, 0.35 * 200.0 / 3250.0, rtol=1e-15)
    assert metrics.rms_error(v + 0.002, v) == pytest.approx(0.002, rel=1e-12)
    assert metrics.rms_error([1.0, -1.0], [0.0, 0.0]) == 1.0
