"""test/warm_kernels.py, the suite's numba warm-up: its parts and their order."""

from __future__ import annotations

import pytest
import warm_kernels


@pytest.mark.parametrize('order', [('arena',), ('arena', 'arena'), ('arena', 'rays')])
def test_an_order_without_each_part_once_is_refused_before_any_work(order, tmp_path):
    with pytest.raises(ValueError, match='each of'):
        warm_kernels.warm(order, tmp_path / 'locks')
    assert not (tmp_path / 'locks').exists()  # nothing locked, nothing compiled


@pytest.mark.parametrize(('worker', 'first'), [(None, 'arena'), ('gw0', 'arena'),
                                                ('gw1', 'agents'), ('gw2', 'arena'),
                                                ('gw7', 'agents')])
def test_neighbouring_workers_start_at_different_parts(worker, first):
    order = warm_kernels.parts_for_worker(worker)
    assert order[0] == first and sorted(order) == sorted(warm_kernels.PARTS)
