"""The README's `bench ros` actually runs, and measures its floor in the same run.

Speed is never asserted (absolute times differ from machine to machine); what is checked is
that the floor is measured in the same run and that the ratios printed are the ratios of what
was measured. `run_bench` is what `bench readme` runs too.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest

from preference_advice_ros.bench import run_bench


@pytest.mark.live
def test_bench_ros_measures_its_floor_in_the_same_run():
    leftovers = set(Path(tempfile.gettempdir()).glob('pa-bench-ck*'))
    values = {k: float(v) for k, v in run_bench(
        ['ros', '--samples', '30', '--runs', '1', '--cap', '20'], timeout=600).items()}
    advice, floor = values['ros.advice_round_trip.p50_ms'], values['floor.p50_ms']
    assert advice > 0 and floor > 0, values
    assert abs(values['advice_ratio_to_floor'] - advice / floor) < 0.002 + 0.01 * advice / floor
    rate = values['ros.team4_preference_advice.iterations_per_s']
    assert rate > 0, values
    iteration = 1000.0 / rate / floor
    assert abs(values['iteration_ratio_to_floor'] - iteration) < 0.02 * iteration + 0.01, values
    assert values['ros.run0.iterations'] == 20  # the cap: a random team does not finish in 20
    assert values['ros.run0.advice_messages'] > 0 and values['ros.run0.lockstep_messages'] > 0
    # The robots' checkpoints went to a folder of the run's own, removed at its end.
    assert set(Path(tempfile.gettempdir()).glob('pa-bench-ck*')) == leftovers
