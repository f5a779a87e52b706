"""Throwaway PreferenceVector subscriber: prints `MESSAGE <json>` for the first COUNT.

Usage: preference_subscriber.py COUNT TIMEOUT. Exits 0 after COUNT messages, 3 when they do
not all come within TIMEOUT s.
"""

import json
import os
import sys
import time

import rclpy
from preference_advice_interfaces.msg import PreferenceVector
from rclpy.node import Node


def main(argv: list[str]) -> int:
    count, timeout = int(argv[1]), float(argv[2])
    rclpy.init()
    node = Node('foundation_preference_subscriber')
    received: list[PreferenceVector] = []
    try:
        node.create_subscription(PreferenceVector, 'preference', received.append, 10)
        print(f'READY domain={node.context.get_domain_id()} pid={os.getpid()}', flush=True)
        deadline = time.monotonic() + timeout
        while len(received) < count and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        for message in received[:count]:
            print('MESSAGE ' + json.dumps({
                'subscriber_pid': os.getpid(),
                'robot': message.robot,
                'run': message.run,
                'iteration': message.iteration,
                'state': message.state,
                'preferences': list(message.preferences),
                'confidence': message.confidence,
                'visits': message.visits,
            }), flush=True)
        if len(received) < count:
            print(f'ONLY {len(received)} of {count} messages in {timeout} s', flush=True)
            return 3
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main(sys.argv))
