"""world_node: the pybullet foraging arena behind reset and step services.

    ros2 run preference_advice_ros world_node --ros-args -p robot_types:=[S-NR,F-NR,S-R,F-R]

Services:
    world/configure  ConfigureWorld  build the arena for a team (robot types, iteration cap)
    world/reset      ResetWorld      start a run from a layout seed; initial states
    world/step       StepWorld       apply one action per robot (-1: done), in robot order
Topic:
    world/arena_state  ArenaState    poses, headings, items, carried / done flags after every
                                     reset and step (every `publish_every` steps)

A thin adapter over `ForagingArena` built exactly as the embedded runner builds it
(`experiments.backends.make_arena`), so the same seed gives the same run bit for bit. Every
`arena.<key>` of config/arena.yaml is a read-only parameter with its description and allowed
values from `ArenaConfig`; `arena.sensing` (pybullet or exact) picks the ray caster.
`publish_every` takes effect at once when set; the other parameters are read-only (a
coordinator configures each trial's arena through world/configure). arena_state numbers
runs from 1, as runs.csv does.
"""

from __future__ import annotations

import dataclasses
import sys

from preference_advice_interfaces.msg import ArenaState
from preference_advice_interfaces.srv import ConfigureWorld, ResetWorld, StepWorld
from rclpy.node import Node

from preference_advice_ros.experiments.backends import make_arena
from preference_advice_ros.nodes import conversions, faults
from preference_advice_ros.nodes.parameters import (
    ParameterError,
    Spec,
    declare,
    section_specs,
)
from preference_advice_ros.nodes.running import (
    NodeMain,
    Refused,
    claim_name,
    finish_parameters,
)
from preference_advice_ros.nodes.validation import check_robot_type
from preference_advice_ros.world.config import ArenaConfig
from preference_advice_ros.world.state import ROBOT_TYPES

PARAMETERS = (
    Spec('robot_types', ['S-NR', 'S-NR', 'S-NR', 'S-NR'], 'One robot type per robot, in '
         'robot order (the arena built at start; a coordinator may configure another).'),
    Spec('max_iterations', 4000, 'Iterations after which a run is truncated (paper: 4000).',
         1, 1_000_000),
    Spec('publish_every', 1, 'Publish arena_state after every n-th step (0: only at reset). '
         'Live.', 0, 1_000_000),
)


class WorldNode(Node):
    """The arena of one team: configure, reset, step; publishes the arena state."""

    def __init__(self) -> None:
        """Declare and check the parameters, build the arena, create the services.

        Raises:
            ParameterError: If a parameter is out of range or a robot type is unknown.
            Refused: If a live world of this name is in the domain already, or the arena's
                configuration cannot be read.
        """
        super().__init__('world_node')
        self.refused = ''
        values = declare(self, PARAMETERS)
        # arena.<key>: config/arena.yaml read now; a launcher passes a profile's values.
        arena = declare(self, section_specs('arena', ArenaConfig, dataclasses.asdict(
            ArenaConfig.from_yaml()), 'config/arena.yaml'))
        self.arena_values = {k.split('.', 1)[1]: v for k, v in arena.items()}
        try:
            ArenaConfig.from_mapping(self.arena_values)
        except ValueError as error:
            raise ParameterError(self.get_fully_qualified_name(), 'arena', str(error)) from None
        for robot_type in values['robot_types']:
            error = check_robot_type(robot_type)
            if error:
                raise ParameterError(self.get_fully_qualified_name(), 'robot_types', error)
        self.publish_every = int(values['publish_every'])
        self.arena = None
        self.run = 0
        self._fault = faults.plan_for('world')  # None unless a fault test asks
        # Before anything is served: a live world of this name (another team in this
        # ROS_DOMAIN_ID) keeps it.
        claim_name(self, on_later_duplicate=self._later_duplicate)
        try:
            error = self._build(list(values['robot_types']), int(values['max_iterations']))
        except (OSError, KeyError) as bad:
            raise Refused(f'cannot read the arena configuration: {bad}') from None
        if error:
            raise ParameterError(self.get_fully_qualified_name(), 'robot_types', error)
        self._state_pub = self.create_publisher(ArenaState, 'world/arena_state',
                                                conversions.ARENA_STATE_QOS)
        self.create_service(ConfigureWorld, 'world/configure', self._on_configure)
        self.create_service(ResetWorld, 'world/reset', self._on_reset)
        self.create_service(StepWorld, 'world/step', self._on_step)
        finish_parameters(self, [*(spec.name for spec in PARAMETERS), *arena], live={
            'publish_every': lambda value: setattr(self, 'publish_every', int(value))})
        self.get_logger().info(
            f'world ready: {len(self.robot_types)} robots ({" ".join(self.robot_types)}), '
            f'cap {self.max_iterations} iterations')

    def _later_duplicate(self, reason: str) -> None:
        """An older live world of this name turned up after start: leave it the name."""
        self.refused = reason
        self.get_logger().error(f'stopping: {reason}')
        self.context.try_shutdown()

    def _build(self, robot_types: list[str], max_iterations: int) -> str:
        if not robot_types:
            return 'no robot types given'
        for robot_type in robot_types:
            error = check_robot_type(robot_type)
            if error:
                return error
        try:
            arena = make_arena(robot_types, max_iterations, self.arena_values)
        except ValueError as error:
            return str(error)
        if self.arena is not None:
            self.arena.close()
        self.arena = arena
        self.robot_types = tuple(robot_types)
        self.max_iterations = max_iterations
        return ''

    def _publish(self) -> None:
        # Runs are numbered from 1 on the topic, as in runs.csv (requests count from 0).
        self._state_pub.publish(conversions.arena_state_message(
            self.run + 1, self.arena.iteration, self.robot_types, self.arena.snapshot()))

    def _on_configure(self, request: ConfigureWorld.Request,
                      response: ConfigureWorld.Response) -> ConfigureWorld.Response:
        if request.max_iterations < 1:
            error = f'max_iterations must be >= 1, got {request.max_iterations}'
        else:
            error = self._build(list(request.robot_types), int(request.max_iterations))
        response.success = not error
        response.error = error
        if not error:
            response.n_states = int(self.arena.n_states)
            response.n_actions = int(self.arena.n_actions)
            self.get_logger().info(f'configured: {" ".join(self.robot_types)}, cap '
                                   f'{self.max_iterations}')
        return response

    def _on_reset(self, request: ResetWorld.Request,
                  response: ResetWorld.Response) -> ResetWorld.Response:
        try:
            states = self.arena.reset(int(request.seed))
        except ValueError as error:
            response.success, response.error = False, f'reset refused: {error}'
            return response
        self.run = int(request.run)
        response.success = True
        response.states = [int(s) for s in states]
        self._publish()
        return response

    def _on_step(self, request: StepWorld.Request,
                 response: StepWorld.Response) -> StepWorld.Response:
        try:  # the arena checks the actions (count, range, done robots) and says what is wrong
            result = self.arena.step(conversions.actions_from_wire(request.actions))
        except (ValueError, RuntimeError) as error:
            response.success, response.error = False, f'step refused: {error}'
            return response
        if self._fault is not None:
            self._fault.at('mid_step', run=self.run, iteration=result.iteration)
        conversions.fill_step_response(response, result, self.arena.metrics())
        every = self.publish_every
        if every and (result.iteration % every == 0 or result.finished or result.truncated):
            self._publish()
        return response

    def destroy_node(self) -> None:
        """Release the physics client too."""
        if self.arena is not None:
            self.arena.close()
        super().destroy_node()



def main(args: list[str] | None = None) -> int:
    """Run the world node until Ctrl-C or shutdown.

    Returns:
        0 after a clean stop (Ctrl-C, SIGTERM or shutdown, however many times), 2 when it
        refused to start (a bad parameter or params file, or its name taken in the domain).
    """
    with NodeMain('world_node', args) as run:
        # One call at a time (the arena is sequential), dispatched by the EventsExecutor: every
        # callback is a plain function.
        node = run.start(WorldNode, events=True)
        executor = run.executors[0]
        executor.add_node(node)
        run.spin(executor)
    return run.code


if __name__ == '__main__':
    sys.exit(main())


__all__ = ['ROBOT_TYPES', 'WorldNode', 'main']
