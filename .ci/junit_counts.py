"""Count the tests that ran in a JUnit report: all, those marked `ros`, and those marked `live`.

`live` tests start the project's nodes.

    python .ci/junit_counts.py build/ci/junit.xml           # <ran> <ros_ran> <live_ran>
    python .ci/junit_counts.py --times build/ci/junit.xml   # seconds per test folder

A test ran when it has no <skipped> element; test/conftest.py records the `ros` and `live`
marks as the testcase properties marker=ros and marker=live. .ci/run fails when a count is
0, or when fewer `live` tests ran than were collected. `--times` sums each
test's time (set-up, call and tear-down, as pytest reports it) by its folder under test/ (the
files directly in test/ are `top`), so a speed pass can compare the suite folder by folder.
With pytest-xdist the sums are worker-seconds: their total exceeds the wall time.
"""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET


def counts(path: str) -> tuple[int, int, int]:
    """(tests that ran, ROS tests that ran, live tests that ran) in the JUnit report."""
    ran = ros = live = 0
    for case in ET.parse(path).getroot().iter('testcase'):
        if case.find('skipped') is not None:
            continue
        marks = {p.get('value') for p in case.iter('property') if p.get('name') == 'marker'}
        ran += 1
        ros += 'ros' in marks
        live += 'live' in marks
    return ran, ros, live


def folder_seconds(path: str) -> dict[str, float]:
    """Seconds of the tests in the JUnit report at `path`, summed per folder under test/."""
    seconds: dict[str, float] = {}
    for case in ET.parse(path).getroot().iter('testcase'):
        # classname is the module's dotted path, e.g. test.ros.test_team (or with a class).
        parts = case.get('classname', '').split('.')
        folder = parts[1] if len(parts) > 2 and not parts[1].startswith('test_') else 'top'
        seconds[folder] = seconds.get(folder, 0.0) + float(case.get('time') or 0.0)
    return dict(sorted(seconds.items(), key=lambda item: -item[1]))


if __name__ == '__main__':
    if sys.argv[1] == '--times':
        times = folder_seconds(sys.argv[2])
        print(', '.join(f'{name} {value:.0f} s' for name, value in times.items())
              + f' (total {sum(times.values()):.0f} worker-seconds)')
    else:
        print(*counts(sys.argv[1]))
