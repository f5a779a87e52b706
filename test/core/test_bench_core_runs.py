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
    # The printed ratio is the median of batch-by-batch ratios (paired, so that a load spike
    # hits both): close to, not equal to, the ratio of the two medians.
    ratio = values['advised_decision_3_advisers_accept_all_us'] / values['learning_update_us']
    assert 0.5 < values['accept_all_ratio_to_update'] / ratio < 2.0, values
