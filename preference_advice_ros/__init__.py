"""preference_advice_ros: a ROS 2 robot team that learns foraging with Preference Advice.

Layers (see docs/design.md):
    core/         learning mathematics, learners, advice mechanisms (pure Python + numpy)
    world/        the foraging arena (pybullet behind one seam)
    experiments/  the paper's five experiments, metrics, figures, report
    nodes/        thin rclpy adapters around the layers above
"""

__version__ = '0.1.0'
