"""Throwaway RequestAdvice client: one request, the answer printed as `RESPONSE <json>`.

Usage: advice_client.py REQUESTER STATE PREFS TIMEOUT  (PREFS comma-separated, may be empty).
Exits 0 with an answer, 3 when the service or the answer does not come within TIMEOUT s.
"""

import json
import os
import sys

import rclpy
from preference_advice_interfaces.srv import RequestAdvice
from rclpy.node import Node


def main(argv: list[str]) -> int:
    requester, state, prefs, timeout = argv[1], int(argv[2]), argv[3], float(argv[4])
    rclpy.init()
    node = Node('foundation_advice_client')
    try:
        client = node.create_client(RequestAdvice, 'request_advice')
        if not client.wait_for_service(timeout_sec=timeout):
            print(f'NO SERVICE after {timeout} s', flush=True)
            return 3
        request = RequestAdvice.Request(
            requester=requester, state=state,
            advisee_preferences=[float(p) for p in prefs.split(',') if p])
        future = client.call_async(request)
        rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
        if not future.done():
            print(f'NO ANSWER after {timeout} s', flush=True)
            return 3
        answer = future.result()
        print('RESPONSE ' + json.dumps({
            'client_pid': os.getpid(),
            'domain': node.context.get_domain_id(),
            'success': answer.success,
            'error': answer.error,
            'adviser': answer.adviser,
            'preferences': list(answer.preferences),
            'confidence': answer.confidence,
            'known': answer.known,
            'probabilities': list(answer.probabilities),
            'q_sum': answer.q_sum,
        }), flush=True)
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main(sys.argv))
