"""The BEM sweep in worker processes (salacia.hull.model._solve_bem; benchmarks/bem_sweep_memory.md).

References: the serial solve in this process (to round-off, 1e-12: each frequency reseeds
the Prony RNG, and the LU's last bits depend only on OpenBLAS's thread count — bit for bit
when the workers' count is this process's, which an environment set after NumPy loaded
breaks: importing dask.distributed, as the study tests do, sets OPENBLAS_NUM_THREADS=1
for the processes started after it), the cache key of `box_hydrodynamics` (unchanged by
the workers), and the errors of a worker that raises,
of one that dies, and of an interrupted wait.  A coarse box (5 m panels, 148 panels with
the lid) keeps each solve well under a second; each worker process costs a few seconds of
start-up.
"""

import os

import numpy as np
import pytest

from salacia.hull import model as hull

L_HULL, B_HULL, H_HULL, DRAUGHT = 60.0, 20.0, 8.0, 4.655   # the default hull (config.ini)
DEPTH, RHO, G = 40.0, 1025.0, 9.81
PANEL = 5.0
OMEGAS = np.linspace(0.3, 2.0, 5)          # reaches the irregular frequencies: with the lid
DIRECTIONS = np.radians([0.0, 30.0])


@pytest.fixture(scope="module")
def body():
    lid_z = hull._lid_position(L_HULL, B_HULL, DRAUGHT, PANEL, H_HULL / 2, G, float(OMEGAS.max()), "auto")
    assert lid_z is not None
    return hull._box_body(L_HULL, B_HULL, DRAUGHT, PANEL, H_HULL / 2, lid_z)


@pytest.fixture(scope="module")
def serial(body):
    return hull._solve_bem(body, OMEGAS, DIRECTIONS, DEPTH, RHO, G, workers=1)


def _assert_equal_to_round_off(a, b):
    """Coordinates exactly, every data variable to 1e-12 of its largest entry (the LU's
    blocking by thread count changes the last bits only)."""
    assert set(a.data_vars) == set(b.data_vars)
    for name in a.coords:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
    for name in a.data_vars:
        va, vb = a[name].values, b[name].values
        np.testing.assert_allclose(vb, va, rtol=0.0, atol=1e-12 * np.max(np.abs(va)), err_msg=name)


def test_worker_sweep_equals_serial_sweep(body, serial, monkeypatch):
    # two frequencies per block: 4 blocks for 2 workers, so each worker is replaced once
    monkeypatch.setattr(hull, "BEM_FREQUENCIES_PER_WORKER", 2)
    assert [b.tolist() for b in hull._frequency_blocks(OMEGAS.size, 2)] == [[0, 1], [2], [3], [4]]
    workers = hull._solve_bem(body, OMEGAS, DIRECTIONS, DEPTH, RHO, G, workers=2)
    _assert_equal_to_round_off(serial, workers)
    np.testing.assert_array_equal(workers["omega"].values, OMEGAS)


def test_worker_sweep_keeps_the_cache_key(tmp_path, monkeypatch):
    args = (L_HULL, B_HULL, DRAUGHT, DEPTH, OMEGAS, np.degrees(DIRECTIONS), RHO, G, PANEL)
    ds_workers = hull.box_hydrodynamics(*args, height=H_HULL, cache_dir=tmp_path / "w", workers=2)
    ds_serial = hull.box_hydrodynamics(*args, height=H_HULL, cache_dir=tmp_path / "s", workers=1)
    assert ds_workers.attrs["salacia_cache_key"] == ds_serial.attrs["salacia_cache_key"]
    _assert_equal_to_round_off(ds_serial, ds_workers)
    assert [p.name for p in (tmp_path / "w").iterdir()] == [p.name for p in (tmp_path / "s").iterdir()]

    def fail(*a, **k):
        raise AssertionError("BEM solver called although the workers' cache holds the result")
    monkeypatch.setattr(hull, "_solve_bem", fail)
    cached = hull.box_hydrodynamics(*args, height=H_HULL, cache_dir=tmp_path / "w")
    for name in ds_workers.data_vars:  # the cache gives back what the workers wrote, exactly
        assert np.array_equal(cached[name].values, ds_workers[name].values), name


def test_worker_count_and_blocks():
    assert hull.bem_worker_count(1) == 0                    # one frequency: in this process
    assert hull.bem_worker_count(39, workers=1) == 0
    assert hull.bem_worker_count(3, workers=8) == 3          # never more than the frequencies
    assert hull.bem_worker_count(39) == 0                    # the default: in this process
    # no more workers than the memory holds: 10^6 panels need 36 TB each
    assert hull.bem_worker_count(39, workers=2, n_panels=1_000_000) == 0
    assert hull.bem_worker_count(39, workers=2, n_panels=148) == 2
    for bad in (0, -1, 1.5):
        with pytest.raises(ValueError, match="workers"):
            hull.bem_worker_count(10, workers=bad)
    for n, w in ((39, 2), (2, 2), (17, 2), (5, 4), (39, 16)):
        blocks = hull._frequency_blocks(n, w)
        assert np.array_equal(np.concatenate(blocks), np.arange(n))
        sizes = [b.size for b in blocks]
        assert max(sizes) <= hull.BEM_FREQUENCIES_PER_WORKER and max(sizes) - min(sizes) <= 1
        assert len(blocks) % w == 0 or len(blocks) == n
    assert [b.size for b in hull._frequency_blocks(39, 2)] == [7, 7, 7, 6, 6, 6]


def test_worker_exception_is_raised_with_its_frequencies(body):
    # directions that are no numbers fail inside the worker, as they do in this process
    with pytest.raises(ValueError, match="could not convert") as serial_error:
        hull._solve_bem(body, OMEGAS[:2], ["north"], DEPTH, RHO, G, workers=1)
    with pytest.raises(ValueError, match="could not convert") as worker_error:
        hull._solve_bem(body, OMEGAS[:2], ["north"], DEPTH, RHO, G, workers=2)
    assert not getattr(serial_error.value, "__notes__", None)
    assert any("in a BEM worker process solving omega = [" in n for n in worker_error.value.__notes__)


class _ExitsWhenUnpickled:
    """Stands for a worker that dies (killed, crashed): unpickling it ends the process."""

    def __reduce__(self):
        return os._exit, (3,)


def test_dead_worker_raises_a_clear_error_not_a_hang(body):
    with pytest.raises(RuntimeError, match="BEM worker process ended abruptly while solving omega = "):
        hull._solve_bem(body, OMEGAS[:2], _ExitsWhenUnpickled(), DEPTH, RHO, G, workers=2)


def test_interrupted_wait_terminates_the_workers(body, monkeypatch):
    """Ctrl-C (KeyboardInterrupt, or `salacia.io.interrupts.Interrupted`) while the parent
    waits for the workers: the exception propagates and every worker process is gone."""
    import concurrent.futures

    from salacia.io.interrupts import Interrupted

    stopped = []
    real_stop = hull._stop_workers

    def recording_stop(pool):
        stopped.extend(pool._processes.values())
        real_stop(pool)

    def interrupted_wait(*a, **k):
        raise Interrupted("interrupted by SIGINT during the model build", 2)

    monkeypatch.setattr(hull, "_stop_workers", recording_stop)
    monkeypatch.setattr(concurrent.futures, "wait", interrupted_wait)
    with pytest.raises(Interrupted):
        hull._solve_bem(body, OMEGAS, DIRECTIONS, DEPTH, RHO, G, workers=2)
    assert len(stopped) == 2
    assert not any(p.is_alive() for p in stopped)
