"""Loading a model in stoppable pieces (issue 24, item 20: Ctrl-C while a
huge model loads)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from earlybird.engines import highs


def _lp(seed: int = 0):
    rng = np.random.default_rng(seed)
    a = sp.random(400, 300, density=0.05, random_state=seed, format="csr")
    return rng.uniform(0, 1, 300), a, rng.uniform(1, 2, 400)


def test_rows_in_pieces_give_the_same_lp(monkeypatch):
    monkeypatch.setattr(highs, "LOAD_CHUNK_NONZEROS", 500)
    cost, a, upper = _lp()
    values = []
    for stop in (None, lambda: False):
        h = highs.new_highs()
        assert highs.pass_model(h, cost, np.zeros(300), np.ones(300), a,
                                np.full(400, -np.inf), upper, None, stop=stop)
        assert h.getNumRow() == 400 and h.getNumNz() == a.nnz
        h.run()
        values.append(h.getInfo().objective_function_value)
    assert abs(values[0] - values[1]) <= 1e-9 * max(1.0, abs(values[0]))


def test_a_stop_between_pieces_ends_the_load(monkeypatch):
    monkeypatch.setattr(highs, "LOAD_CHUNK_NONZEROS", 500)
    cost, a, upper = _lp(1)
    asked = []

    def stop() -> bool:
        asked.append(1)
        return len(asked) > 2

    h = highs.new_highs()
    assert not highs.pass_model(h, cost, np.zeros(300), np.ones(300), a,
                                np.full(400, -np.inf), upper, None, stop=stop)
    assert 0 < h.getNumRow() < 400 and len(asked) == 3
