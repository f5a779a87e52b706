"""`preference-advice bench readme`: the section between the markers, and nothing else."""

import pytest

from preference_advice_ros import bench

WORLD = {'ratio_to_floor': '1.4', 'floor.us_per_robot_step': '9.0', 'us_per_robot_step': '12.6',
         'ratio_to_sphere_floor': '2.9', 'floor_spheres.us_per_robot_step': '4.3',
         'pybullet_share': '0.70'}
CORE = {'accept_all_ratio_to_update': '20.0', 'learning_update_us': '1.2',
        'advised_decision_3_advisers_accept_all_us': '24.0', 'advised_ratio_to_update': '7.0',
        'advised_decision_3_advisers_us': '8.4'}
EXPERIMENTS = {'ratio_to_floor': '3.0', 'floor.us_per_robot_step': '9.0',
               'us_per_robot_step': '27.0', 'suite_minutes_estimate': '19.0', 'cores': '2',
               'suite_robot_steps_estimate': '84616232',
               'suite_robot_steps_source': 'committed manifest x',
               'robot_steps_per_cpu_second': '37000'}
ROS = {'advice_ratio_to_floor': '1.1', 'floor.p50_ms': '1.3',
       'ros.advice_round_trip.p50_ms': '1.43', 'iteration_ratio_to_floor': '8.0',
       'ros.team4_preference_advice.iterations_per_s': '96',
       'cpu_bound_iteration_ratio_to_floor': '5.5', 'cores': '2',
       'ros.team4_preference_advice.cpu_ms_per_iteration': '14.3'}


def _readme(tmp_path):
    path = tmp_path / 'README.md'
    path.write_text(f'# t\n\nbefore\n{bench.BEGIN}\nold numbers\n{bench.END}\nafter\n',
                    encoding='utf-8')
    return path


def test_the_section_between_the_markers_is_replaced(tmp_path, monkeypatch):
    path = _readme(tmp_path)
    results = {'world': WORLD, 'core': CORE, 'experiments': EXPERIMENTS, 'ros': ROS}
    monkeypatch.setattr(bench, 'run_bench', lambda words, timeout=0: results[words[0]])
    assert bench.main(['--readme', str(path), '--quick']) == 0
    text = path.read_text(encoding='utf-8')
    assert text.startswith('# t\n\nbefore\n') and text.endswith(f'{bench.END}\nafter\n')
    assert 'old numbers' not in text
    for value in ('1.4', '20.0', '3.0', '1.1', '8.0', '19.0 minutes', '84.6 million', '5.5',
                  '14.3 ms'):
        assert value in text, value
    assert bench.machine()['cores'] in text


def test_a_failing_benchmark_writes_nothing(tmp_path, monkeypatch):
    path = _readme(tmp_path)
    before = path.read_bytes()

    def fail(words, timeout=0):
        raise RuntimeError('bench world failed (1): boom')

    monkeypatch.setattr(bench, 'run_bench', fail)
    with pytest.raises(RuntimeError, match='boom'):
        bench.main(['--readme', str(path)])
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ['README.md']


def test_a_readme_without_markers_is_refused_before_any_benchmark(tmp_path, monkeypatch):
    path = tmp_path / 'README.md'
    path.write_text('# no markers\n', encoding='utf-8')
    ran = []
    monkeypatch.setattr(bench, 'run_bench', lambda words, timeout=0: ran.append(words))
    with pytest.raises(ValueError, match='performance:begin'):
        bench.main(['--readme', str(path), '--no-ros'])
    assert ran == [] and path.read_text(encoding='utf-8') == '# no markers\n'
