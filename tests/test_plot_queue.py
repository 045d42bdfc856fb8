"""The figure queue: recorded plotting calls drawn in order, here or on workers, to the same files."""

import sys

import numpy as np

from frfdd.dynamics.response import FRF
from frfdd.plot import plot_frf_overlay
from frfdd.plot.queue import FigureQueue


def _curves():
    freqs = np.linspace(2.0, 56.0, 60)
    data = (1.0 / (30.0**2 - freqs**2 + 3j * freqs))[:, None, None] * np.ones((1, 1, 1))
    return {"one": FRF(freqs, data, ["1:ux"], ["1:ux"], "receptance")}


def test_calls_are_made_in_order_and_the_queue_empties(tmp_path):
    queue = FigureQueue()
    paths = [tmp_path / f"f{k}.png" for k in range(3)]
    for k, path in enumerate(paths):
        queue.add(plot_frf_overlay, _curves(), "1:ux", "1:ux", path, title=f"figure {k}")
    assert len(queue) == 3
    assert queue.draw() == paths
    assert len(queue) == 0 and queue.draw() == []
    assert all(p.stat().st_size > 1000 for p in paths)


def test_figures_drawn_on_workers_are_the_same_files(tmp_path, monkeypatch):
    here, there = tmp_path / "here.png", tmp_path / "there.png"
    queue = FigureQueue()
    queue.add(plot_frf_overlay, _curves(), "1:ux", "1:ux", here, title="t")
    queue.draw(n_jobs=2)  # matplotlib is loaded in this test process: drawn here
    # as in a fresh study process that has not loaded matplotlib: drawn on two workers
    monkeypatch.delitem(sys.modules, "matplotlib")
    queue.add(plot_frf_overlay, _curves(), "1:ux", "1:ux", there, title="t")
    queue.add(plot_frf_overlay, _curves(), "1:ux", "1:ux", tmp_path / "second.png", title="t")
    assert queue.draw(n_jobs=2) == [there, tmp_path / "second.png"]
    monkeypatch.undo()
    assert here.read_bytes() == there.read_bytes()


def test_a_bad_worker_count_is_refused_and_the_calls_kept(tmp_path):
    import pytest

    from frfdd.errors import OptionError

    queue = FigureQueue()
    queue.add(plot_frf_overlay, _curves(), "1:ux", "1:ux", tmp_path / "f.png")
    for n_jobs in (0, -1, 1.5, True):
        with pytest.raises(OptionError, match="n_jobs"):
            queue.draw(n_jobs)
    assert len(queue) == 1 and not (tmp_path / "f.png").exists()
