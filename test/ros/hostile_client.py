"""A hostile advice client for test_hostile_ticks.py: far-future ticks, as fast as answered.

    python hostile_client.py <k>

Asks /robot_0 (as robot_1) and /robot_1 (as robot_0) for ticks no lockstep reaches, one
outstanding request per robot as a plain client has, until it is killed. Prints 'hostile
ready' once both services are there, then each new kind of answer (digits left out).
"""

from __future__ import annotations

import re
import sys

import rclpy
from preference_advice_interfaces.srv import RequestAdvice


def main() -> None:
    """Ask until killed."""
    rclpy.init()
    node = rclpy.create_node(f'hostile_{sys.argv[1]}')
    clients = [(node.create_client(RequestAdvice, f'/robot_{i}/request_advice'),
                f'robot_{1 - i}') for i in (0, 1)]
    for client, _ in clients:
        client.wait_for_service(timeout_sec=30)
    print('hostile ready', flush=True)
    kinds: set[str] = set()
    sent = 0
    while True:
        tick = 2**64 - 1 - sent % 1000 if sent % 2 else 10**18 + sent
        futures = [client.call_async(RequestAdvice.Request(requester=requester, state=5,
                                                           tick=tick))
                   for client, requester in clients]
        for future in futures:
            rclpy.spin_until_future_complete(node, future, timeout_sec=10)
            if future.done():
                error = future.result().error
                kind = re.sub(r'\d+', 'N', error)
                if kind not in kinds:
                    kinds.add(kind)
                    print(f'hostile answer: {error}', flush=True)
        sent += 1


if __name__ == '__main__':
    main()
