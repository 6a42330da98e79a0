"""The search's budget: on which training records the fits iterate (search.Search.coarse_idx)."""
from __future__ import annotations

from types import SimpleNamespace

from gearcore.diagnosis import search


def _run(torques_Nm: list[float]) -> search.Search:
    recs = [SimpleNamespace(torque=t) for t in torques_Nm]
    problem = SimpleNamespace(train_idx=list(range(len(recs))), recs=recs, train_blocks=[])
    return search.Search(problem, [], search.Ledger())


def test_fits_iterate_on_every_other_record_where_each_load_keeps_two():
    # the suite's and the rig cases' 18-point sets: 12 training records, 6 of each load
    run = _run([500.0] * 6 + [5000.0] * 6)
    assert run.coarse_idx() == [0, 2, 4, 6, 8, 10]
    # one load, four records: the half keeps two of them
    assert _run([5000.0] * 4).coarse_idx() == [0, 2]


def test_fits_iterate_on_every_record_where_the_half_would_lose_a_load():
    # the half (records 0, 2, 4: 500, 500, 5000 N m) would keep one record of 5000 N m: all six are kept
    assert _run([500.0, 5000.0, 500.0, 5000.0, 5000.0, 500.0]).coarse_idx() == [0, 1, 2, 3, 4, 5]
    # three records: a half of two cannot hold two records of each of two loads
    assert _run([500.0, 500.0, 5000.0]).coarse_idx() == [0, 1, 2]
    assert _run([500.0, 5000.0]).coarse_idx() == [0, 1]
