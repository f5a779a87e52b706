"""Throwaway PreferenceVector publisher: one message every 20 ms on `preference`.

Message i carries values the test recomputes from i; `robot` is `pub-<pid>`. Prints
`READY domain=<id> pid=<pid>` once the publisher exists, then publishes until interrupted.
"""

import os
import sys

import rclpy
from preference_advice_interfaces.msg import PreferenceVector
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node


class PreferencePublisher(Node):
    """Publishes a numbered sequence of preference vectors."""

    def __init__(self) -> None:
        super().__init__('foundation_preference_publisher')
        self.robot = f'pub-{os.getpid()}'
        self.iteration = 0
        self.publisher = self.create_publisher(PreferenceVector, 'preference', 10)
        self.timer = self.create_timer(0.02, self.publish)

    def publish(self) -> None:
        i = self.iteration
        self.publisher.publish(PreferenceVector(
            robot=self.robot, run=7, iteration=i, state=1000 + i,
            preferences=[i + 0.25 * a for a in range(4)], confidence=(i % 10) / 10.0,
            visits=2 * i))
        self.iteration += 1


def main(args=None) -> None:
    rclpy.init(args=args)
    node = PreferencePublisher()
    print(f'READY domain={node.context.get_domain_id()} pid={os.getpid()}', flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main(sys.argv)
