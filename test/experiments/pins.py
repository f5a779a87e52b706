"""The pinned trajectory: SHA-256 of every result CSV of a tiny embedded suite (all five
experiments), kept in pins.json next to this file and checked by test_end_to_end.py, and of
a small run of experiments 6 and 7 (checked by test_exp67.py).

Any change to the learner, the mechanisms, the arena, the seeds or config/ that moves a
single bit of a result fails that test. When the change is meant to move results,
regenerate the pins with one command and commit pins.json with the change:

    .venv/bin/python test/experiments/pins.py --regen

Without `--regen` it recomputes and compares, writing nothing.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
from pathlib import Path

PINS = Path(__file__).with_name('pins.json')
REGEN = '.venv/bin/python test/experiments/pins.py --regen'
#: The tiny suite (also the fixture of test_end_to_end.py): 2 trials, 3 runs, cap 150.
TINY = dict(trials=2, runs_team=3, runs_single=3, expert_runs=(1, 2, 3), max_iterations=150,
            seed=7)
EXPERIMENTS = (1, 2, 3, 4, 5)


def digests(out: Path) -> dict[str, str]:
    """exp<N>/runs.csv and exp<N>/relevance.csv of a suite in `out` -> their SHA-256."""
    return {f'exp{n}/{name}': hashlib.sha256((out / f'exp{n}' / name).read_bytes()).hexdigest()
            for n in EXPERIMENTS for name in ('runs.csv', 'relevance.csv')}


#: Experiments 6 and 7 (beyond the paper): one trial of four one-robot conditions (a budgeted
#: baseline, Preference Advice, a lying and an honest expert), also run by test_exp67.py.
SMALL_67 = dict(trials=1, runs_team=3, runs_single=3, expert_runs=(1, 2, 3),
                max_iterations=150, seed=7)
SMALL_67_CONDITIONS = ((7, 'single_early_b100'), (7, 'single_preference_advice'),
                       (6, 'single_liar_expert'), (6, 'single_expert'))


def pinned() -> dict[str, str]:
    """The committed digests."""
    return json.loads(PINS.read_text())['sha256']


def pinned_small_67() -> str:
    """The committed digest of the experiment 6 and 7 conditions' rows."""
    return json.loads(PINS.read_text())['small_67_sha256']


def run_small_67(out: Path) -> object:
    """Run SMALL_67_CONDITIONS into `out`; return the plan."""
    from preference_advice_ros.experiments import suite
    from preference_advice_ros.experiments.settings import Settings

    options = suite.SuiteOptions(Settings(**SMALL_67), (6, 7), out, 1, 'embedded',
                                 progress=False)
    the_plan = suite.plan(options, conditions=list(SMALL_67_CONDITIONS))
    suite.run_plans([the_plan], 1, 'embedded', False, lambda text: None, str(out))
    return the_plan


def small_67_digest(the_plan: object) -> str:
    """SHA-256 of the runs.csv rows (communication columns) and relevance.csv rows of the
    small experiment 6 and 7 run, in SMALL_67_CONDITIONS order."""
    from preference_advice_ros.experiments import results

    text = ''
    for exp, name in SMALL_67_CONDITIONS:
        job = the_plan.trial_jobs[(exp, name, 0)]
        records = results.records_from_trial(results.read_trial(Path(job.path),
                                                                job.fingerprint))
        text += results.csv_text(results.COMMUNICATION_COLUMNS,
                                 results.communication_rows(name, 0, records))
        text += results.csv_text(results.RELEVANCE_COLUMNS,
                                 results.relevance_rows(name, 0, records))
    return hashlib.sha256(text.encode('utf-8')).hexdigest()


def run_tiny_suite(out: Path, n_jobs: int = 2) -> None:
    """The tiny suite, embedded, into `out`."""
    from preference_advice_ros.experiments.settings import Settings, StatsSettings
    from preference_advice_ros.experiments.suite import SuiteOptions, run_suite

    run_suite(SuiteOptions(Settings(**TINY), EXPERIMENTS, out, n_jobs, 'embedded',
                           StatsSettings(), progress=False), on_message=lambda text: None)


def main(argv: list[str] | None = None) -> int:
    """Recompute the digests; --regen writes them to pins.json."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--regen', action='store_true', help='write pins.json')
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as folder:
        run_tiny_suite(Path(folder))
        now = digests(Path(folder))
    with tempfile.TemporaryDirectory() as folder:
        small = small_67_digest(run_small_67(Path(folder)))
    if args.regen:
        PINS.write_text(json.dumps({'settings': {**TINY, 'expert_runs': list(
            TINY['expert_runs'])}, 'regenerate': REGEN, 'sha256': now,
            'small_67_sha256': small}, indent=2) + '\n')
        print(f'wrote {PINS}')
        return 0
    changed = sorted(k for k in now if pinned().get(k) != now[k])
    if small != pinned_small_67():
        changed.append('experiments 6 and 7 (small run)')
    print('pins match' if not changed else f'changed: {", ".join(changed)}')
    return 1 if changed else 0


if __name__ == '__main__':
    sys.exit(main())
