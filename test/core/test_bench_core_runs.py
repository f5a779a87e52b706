"""The README's `bench core` actually runs, and divides by the update it measured.

Speed is never asserted (absolute times differ from machine to machine). `run_bench` is what
`bench readme` runs too.
"""

from __future__ import annotations

from preference_advice_ros.bench import run_bench


def test_bench_core_measures_the_update_it_divides_by():
    values = {k: float(v) for k, v in run_bench(
        ['core', '--calls', '200', '--batches', '3'], timeout=300).items()}
    for key in ('advised_decision_3_advisers_us', 'advised_decision_3_advisers_accept_all_us',
                'unadvised_decision_us', 'learning_update_us', 'adviser_answer_us'):
        assert values[key] > 0, (key, values)
    # The ratios to the update measured in the same run are printed. Not compared with the
    # medians above: each is the median of batch-by-batch ratios, and under load (CI, 3
    # batches) one spike moved it from 4.2 to 16.
    for key in ('accept_all_ratio_to_update', 'advised_ratio_to_update'):
        assert 0 < values[key] < float('inf'), (key, values)
