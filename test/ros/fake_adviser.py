"""A misbehaving adviser at /robot_1 for fault tests: slow, or answering malformed advice.

    python fake_adviser.py slow 0.2     answers correctly-shaped advice after 0.2 s
    python fake_adviser.py nan          answers at once with NaN preference levels
    python fake_adviser.py short        answers at once with 3 preference levels
    python fake_adviser.py impostor     answers at once, but as robot_7
"""

import sys
import time

import rclpy
from preference_advice_interfaces.srv import RequestAdvice
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node


def main() -> None:
    mode = sys.argv[1]
    delay = float(sys.argv[2]) if len(sys.argv) > 2 else 0.0
    rclpy.init()
    node = Node('robot_node_advice', namespace='/robot_1')
    served = [0]

    def answer(request, response):
        served[0] += 1
        if mode == 'slow':
            time.sleep(delay)
        response.success = True
        response.adviser = 'robot_7' if mode == 'impostor' else 'robot_1'
        response.preferences = [0.5, -0.0625, -0.0625, -0.0625]
        if mode == 'nan':
            response.preferences = [float('nan'), 0.0, 0.0, 0.0]
        if mode == 'short':
            response.preferences = [0.1, 0.0, 0.0]
        response.probabilities = [0.9, 0.0333, 0.0333, 0.0334]
        response.confidence = 0.8
        response.known = True
        response.q_sum = 10.0
        print(f'served {served[0]}', flush=True)
        return response

    node.create_service(RequestAdvice, 'request_advice', answer)
    print('fake adviser ready', flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
