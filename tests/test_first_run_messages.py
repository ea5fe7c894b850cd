"""What a first run says while it works (salacia.io.progress): the hull BEM sweep names its
frequencies and cache and counts them with an ETA; a cold numba cache is announced once,
and the run's progress bar starts after the first compiled call, so its ETA leaves the
compilation out.  Each note appears once, also in a log file."""

import io

import numpy as np

from salacia import runner, triton
from salacia.hull import model as hull
from salacia.io import progress


class _Log(io.StringIO):
    """A log file as stderr: not a TTY."""

    def isatty(self):
        return False


def test_notes_only_inside_console_progress_and_once_per_key(capsys):
    progress.note("outside: log only", key="t-outside")
    with progress.console_progress():
        assert progress.enabled()
        progress.note("shown once", key="t-once")
        progress.note("shown once", key="t-once")
        with progress.console_progress(False):  # an inner "off" does not switch an outer "on" off
            assert progress.enabled()
    assert not progress.enabled()
    err = capsys.readouterr().err
    assert err.count("shown once") == 1 and "outside" not in err


def test_bem_sweep_says_what_it_solves_and_counts_the_frequencies(tmp_path, capsys):
    omegas = np.array([0.6, 0.9, 1.2])
    with progress.console_progress():
        hull.box_frequency_sweep(20.0, 10.0, 2.0, 40.0, omegas, 30.0, panel_size=4.0, cache_dir=tmp_path)
    err = capsys.readouterr().err
    assert err.count("hull BEM: 3 frequencies on") == 1
    assert f"cached in {tmp_path} for the next runs" in err
    assert "3/3" in err  # the bar of the frequencies
    with progress.console_progress():  # the second time: read from the cache, nothing to say
        hull.box_frequency_sweep(20.0, 10.0, 2.0, 40.0, omegas, 30.0, panel_size=4.0, cache_dir=tmp_path)
    assert "hull BEM" not in capsys.readouterr().err


def test_cold_kernel_cache_is_announced(monkeypatch, capsys):
    monkeypatch.setattr(triton, "kernels_cached", lambda: False)
    runner.kernels_note(True)
    assert "compiling the model's kernels, first run of this version only" in capsys.readouterr().err
    monkeypatch.setattr(triton, "kernels_cached", lambda: True)
    monkeypatch.setitem(progress._state, "said", set())
    runner.kernels_note(True)
    assert capsys.readouterr().err == ""


def test_run_bar_starts_at_the_first_callback(monkeypatch):
    log = _Log()
    monkeypatch.setattr("sys.stderr", log)
    bar, on_progress = runner._progress_bar(10.0, "r")
    assert log.getvalue() == ""  # nothing before the first compiled call returned
    on_progress(0.05)
    on_progress(10.0)
    bar.close()
    lines = [s for s in log.getvalue().replace("\r", "\n").splitlines() if s.strip()]
    assert lines and "10.00/10.0 s simulated" in lines[-1]
    assert len(lines) <= 3  # throttled in a log file: not one line per update


def test_bem_blocks_in_workers_are_counted_as_they_finish(capsys):
    """Several worker blocks: the parent's bar counts the frequencies of finished blocks and
    stops at the first failed one."""
    from concurrent.futures import Future

    futures = [Future() for _ in range(3)]
    for f in futures:
        f.set_result([])
    done = hull._wait_for_blocks(futures, [8, 8, 7], show_progress=True)
    assert done == set(futures) and "23/23" in capsys.readouterr().err
    failed = [Future(), Future()]
    failed[0].set_exception(RuntimeError("block failed"))
    done = hull._wait_for_blocks(failed, [8, 8], show_progress=True)  # the other never finishes
    assert failed[0] in done and failed[1] not in done
