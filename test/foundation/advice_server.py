"""Throwaway RequestAdvice server for the cross-process tests (not a project node).

Answers with values the test can recompute from the request, names itself after its process
id so the test can tell the answer crossed processes, and refuses an empty requester so the
error path crosses too. Prints `READY domain=<id> pid=<pid>` once the service exists.
"""

import os
import sys

import rclpy
from preference_advice_interfaces.srv import RequestAdvice
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node


class AdviceServer(Node):
    """Serves `request_advice` with a deterministic answer."""

    def __init__(self) -> None:
        super().__init__('foundation_advice_server')
        self.adviser = f'server-{os.getpid()}'
        self.service = self.create_service(RequestAdvice, 'request_advice', self.on_request)

    def on_request(self, request: RequestAdvice.Request,
                   response: RequestAdvice.Response) -> RequestAdvice.Response:
        response.adviser = self.adviser
        if not request.requester:
            response.success = False
            response.error = 'requester: must not be empty'
            return response
        response.success = True
        response.preferences = [request.state / 1000.0 + a for a in range(4)]
        response.confidence = (request.state % 100) / 100.0
        response.known = request.state % 2 == 0
        response.probabilities = [0.25] * 4
        response.q_sum = float(sum(request.advisee_preferences))
        return response


def main(args=None) -> None:
    rclpy.init(args=args)
    node = AdviceServer()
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
