"""The core imports and runs with rclpy and pybullet made unimportable."""

from __future__ import annotations

import subprocess
import sys

BLOCKER = """
import sys
class Blocker:
    def find_spec(self, name, path=None, target=None):
        root = name.split('.')[0]
        if root in ('rclpy', 'pybullet', 'pybullet_data', 'preference_advice_interfaces',
                    'rosidl_runtime_py', 'std_msgs'):
            raise ImportError(f'blocked: {name}')
        return None
sys.meta_path.insert(0, Blocker())
for name in list(sys.modules):
    if name.split('.')[0] in ('rclpy', 'pybullet'):
        del sys.modules[name]
import preference_advice_ros.core as core
from preference_advice_ros.core import bench, preference, learner, advice, agent, seeding
a = core.RobotAgent('a', 'S-NR', 10, 4, seed=1)
b = core.RobotAgent('b', 'S-NR', 10, 4, seed=2)
a.begin_run(); a.learn(3, None, False); print(a.act(3, [b]))
try:
    import rclpy
except ImportError:
    print('rclpy blocked')
bad = [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'pybullet')]
print('loaded', bad)
"""


def test_core_imports_without_rclpy_and_pybullet() -> None:
    result = subprocess.run([sys.executable, '-c', BLOCKER], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[1:] == ['rclpy blocked', 'loaded []']
    assert lines[0] in {'0', '1', '2', '3'}
