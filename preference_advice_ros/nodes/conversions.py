"""Conversions between preference_advice_interfaces messages and plain Python / core types.

Kept in one place so every node converts the same way, and so the wire format can be
checked against the core types in tests without a running graph.
"""

from __future__ import annotations

from collections.abc import Sequence

from preference_advice_interfaces.msg import AdviceEvent, ArenaState, PreferenceVector, RunMetrics
from preference_advice_interfaces.srv import EndRun, RequestAdvice, StepWorld
from rclpy.qos import DurabilityPolicy, QoSProfile

from preference_advice_ros.core.interfaces import Advice
from preference_advice_ros.nodes.validation import AdviceReply

#: world/arena_state's QoS, the world's and the view's: reliable, the last 10 kept for
#: subscribers that join late, so a view started after a reset (or whose match with the world
#: completes after it) draws the arena as it is. Volatile subscribers are served as before.
ARENA_STATE_QOS = QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: The action sent for a robot that is done and takes no action (StepWorld.srv).
NO_ACTION = -1


def fill_advice_response(response: RequestAdvice.Response, adviser: str,
                         reply: AdviceReply) -> RequestAdvice.Response:
    """Copy a handler's reply into a RequestAdvice response."""
    response.success = reply.success
    response.error = reply.error
    response.adviser = adviser
    advice = reply.advice
    if advice is not None:
        response.preferences = [float(k) for k in advice.preferences]
        response.confidence = float(advice.confidence)
        response.known = bool(advice.known)
        response.probabilities = [float(p) for p in advice.probabilities]
        response.q_sum = float(advice.q_sum)
        response.q_values = [float(q) for q in advice.q_values]
    return response


def preference_message(robot: str, run: int, iteration: int, state: int, advice: Advice,
                       visits: int) -> PreferenceVector:
    """A robot's preference vector and confidence for its current state."""
    return PreferenceVector(robot=robot, run=run, iteration=iteration, state=int(state),
                            preferences=[float(k) for k in advice.preferences],
                            confidence=float(advice.confidence), visits=int(visits))


def advice_event_message(advisee: str, run: int, iteration: int, state: int,
                         requested: bool, polled: Sequence[str], accepted: Sequence[str],
                         unavailable: Sequence[str], relevance: Sequence[tuple[str, float]],
                         action: int) -> AdviceEvent:
    """What the advice mechanism did at one step."""
    return AdviceEvent(advisee=advisee, run=run, iteration=iteration, state=int(state),
                       requested=bool(requested), polled=list(polled),
                       accepted=list(accepted), unavailable=list(unavailable),
                       advisers=[name for name, _ in relevance],
                       relevance=[float(omega) for _, omega in relevance],
                       action=int(action))


def actions_to_wire(actions: Sequence[int | None]) -> list[int]:
    """Actions with None (robot done) as NO_ACTION."""
    return [NO_ACTION if a is None else int(a) for a in actions]


def actions_from_wire(actions: Sequence[int]) -> list[int | None]:
    """Actions with NO_ACTION as None."""
    return [None if a == NO_ACTION else int(a) for a in actions]


def fill_step_response(response: StepWorld.Response, result, metrics) -> StepWorld.Response:  # noqa: ANN001
    """Copy an arena StepResult and its running metrics into a StepWorld response."""
    response.success = True
    response.states = [int(s) for s in result.states]
    response.rewards = [float(r) for r in result.rewards]
    response.done = [bool(d) for d in result.done]
    response.finished = bool(result.finished)
    response.truncated = bool(result.truncated)
    response.iteration = int(result.iteration)
    response.effort = [int(e) for e in metrics.effort]
    response.total_reward = [float(r) for r in metrics.reward]
    return response


def arena_state_message(run: int, iteration: int, robot_types: Sequence[str],
                        snapshot) -> ArenaState:  # noqa: ANN001
    """The arena's poses, items, layout and rays from `ForagingArena.snapshot()`."""
    robots = snapshot.robots
    items = [snapshot.items[k] for k in snapshot.assignment]  # item i = robot i's item
    c = snapshot.config
    rays = [ray for seen in snapshot.rays for ray in seen]
    return ArenaState(
        run=run, iteration=iteration, robot_types=list(robot_types),
        robot_x=[float(r[0]) for r in robots], robot_y=[float(r[1]) for r in robots],
        robot_heading=[float(r[2]) for r in robots],
        carrying=[bool(c) for c in snapshot.carrying], done=[bool(d) for d in snapshot.done],
        item_x=[float(i[0]) for i in items], item_y=[float(i[1]) for i in items],
        zone_x=float(snapshot.layout.zone[0]), zone_y=float(snapshot.layout.zone[1]),
        terrain_x=float(snapshot.terrain[0]), terrain_y=float(snapshot.terrain[1]),
        obstacle_x=[float(o[0]) for o in snapshot.layout.obstacles],
        obstacle_y=[float(o[1]) for o in snapshot.layout.obstacles],
        ray_distance=[-1.0 if d is None else float(d) for d, _ in rays],
        ray_hit=[-1 if kind is None else int(kind == 'terrain') for _, kind in rays],
        arena_size=float(c.size), zone_diameter=float(c.zone_diameter),
        terrain_diameter=float(c.terrain_diameter),
        obstacle_diameter=float(c.obstacle_diameter), item_diameter=float(c.item_diameter),
        robot_diameter=float(c.robot_diameter), sensor_range=float(c.sensor_range),
        ray_spacing=float(c.ray_spacing), ray_count=int(c.ray_count))


def run_metrics_message(experiment: int, condition: str, trial: int, run: int,
                        record) -> RunMetrics:  # noqa: ANN001
    """A runner RunRecord as a RunMetrics message (NaN advice shares without advice)."""
    nan = float('nan')
    has_advice = record.advice_requested is not None
    return RunMetrics(
        experiment=experiment, condition=condition, trial=trial, run=run,
        iterations=int(record.iterations), effort=int(record.effort),
        avg_reward=float(record.avg_reward), has_advice=has_advice,
        advice_requested=float(record.advice_requested) if has_advice else nan,
        advice_accepted=float(record.advice_accepted) if has_advice else nan,
        advice_polls=int(record.advice_polls or 0), advice_given=int(record.advice_given or 0))


def robot_run_from_end(response: EndRun.Response):  # noqa: ANN201
    """An EndRun response as the runner's RobotRun."""
    from preference_advice_ros.experiments.protocols import RobotRun

    return RobotRun(int(response.steps), int(response.requested_steps),
                    int(response.accepted_steps), float(response.total_reward),
                    tuple(zip(response.advisers, (float(w) for w in response.relevance),
                              strict=True)), int(response.advice_polls),
                    int(response.advice_given))
