"""The per-point state a sweep keeps in memory (foldopt.sweep.records)."""

from __future__ import annotations

import numpy as np

from foldopt.sweep.records import Coefficients


def test_coefficients_keep_every_size_exactly():
    """Points of different basis sizes (``basis.degree: auto``): each comes back exactly
    as set, the table widens without touching earlier rows, and a point set again
    with fewer coefficients loses its old tail."""
    rng = np.random.default_rng(3)
    store = Coefficients(6)
    given = {0: (rng.random(5), rng.random(5)), 3: (rng.random(9), rng.random(7)),
             4: (rng.random(3), rng.random(17))}
    for k, (tau, gamma) in given.items():
        store.set(k, tau, gamma)
    for k, (tau, gamma) in given.items():
        got = store.get(k)
        assert got is not None
        np.testing.assert_array_equal(got[0], tau)
        np.testing.assert_array_equal(got[1], gamma)
    assert store.get(1) is None and store.get(5) is None
    tau_table, gamma_table = store.table(0), store.table(1)
    assert tau_table.shape == (6, 9) and gamma_table.shape == (6, 17)
    np.testing.assert_array_equal(tau_table[3], given[3][0])
    assert np.isnan(tau_table[0, 5:]).all() and np.isnan(tau_table[1]).all()
    store.set(3, np.ones(2), np.ones(2))  # the widest tau set again, with fewer
    assert store.get(3)[0].size == 2 and store.table(0).shape == (6, 5)
    assert np.isnan(store.table(0)[3, 2:]).all()
    got = store.get(4)
    got[0][0] = 99.0  # a copy: the store is not changed through it
    assert store.get(4)[0][0] == given[4][0][0]
    store.table(0)[4, 0] = 99.0  # the same for the table
    assert store.get(4)[0][0] == given[4][0][0]
    assert Coefficients(3).table(1).shape == (3, 0)
