"""`preference-advice view`: watch a running team's arena live, or record it headless.

    preference-advice view [--prefix P]                      a live matplotlib window
    preference-advice view --gif run.gif [--frames 100]      headless: an animated GIF
    preference-advice view --png-every 10 frames/            headless: a PNG every 10 iterations
    ros2 run preference_advice_ros view_node --ros-args ...   (the same; options after --)

Draws what <prefix>/world/arena_state says (walls, obstacles, rough terrain, target zone,
items, robots with heading, sensing rays and the trails of the current run, as
`preference-advice render` does) and, from every <prefix>/robot_<i>/advice_events, each
robot's last advice: whom it polled, whose advice it accepted (a solid line to a teammate,
dashed when only polled), who was unavailable, and the action it chose. It only
subscribes, so it works against any running team: started by `preference-advice team`, by
`ros2 launch`, or node by node; started before or after the team.

Headless it stops after --frames pictures, after --timeout seconds, or on Ctrl-C, and the
GIF holds what it recorded (written atomically). The window stops when it is closed.
"""

from __future__ import annotations

import argparse
import io
import os
import re
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt

from preference_advice_ros.world import render  # chooses Agg; a window switches to TkAgg

_EVENTS = re.compile(r'^(?P<ns>.*)/(?P<robot>robot_\d+)/advice_events$')
#: Seconds between discoveries of robots' advice_events topics.
DISCOVER_S = 0.5


def snapshot_from_message(msg) -> tuple[render.Snapshot, bool]:  # noqa: ANN001 - ArenaState
    """The arena as `render.draw` takes it, from one ArenaState message; and rays or not.

    A message without the layout (a world from before issue 15) gives an arena of the
    configured size with no obstacles, zone or rays.

    Raises:
        ValueError: If the message's lists disagree in length or its geometry is invalid.
    """
    import dataclasses

    from preference_advice_ros.world.config import ArenaConfig
    from preference_advice_ros.world.layout import Layout

    n = len(msg.robot_x)
    lengths = {len(msg.robot_y), len(msg.robot_heading), len(msg.carrying), len(msg.done),
               len(msg.item_x), len(msg.item_y), len(msg.robot_types)}
    if lengths != {n}:
        raise ValueError(f'arena_state lists disagree in length (robots: {n}, others: '
                         f'{sorted(lengths)})')
    config = ArenaConfig()
    if msg.arena_size > 0:
        config = dataclasses.replace(
            config, size=msg.arena_size, zone_diameter=msg.zone_diameter,
            terrain_diameter=msg.terrain_diameter, obstacle_diameter=msg.obstacle_diameter,
            item_diameter=msg.item_diameter, robot_diameter=msg.robot_diameter,
            sensor_range=msg.sensor_range, ray_spacing=msg.ray_spacing,
            ray_count=max(1, int(msg.ray_count)))
    robots = tuple((float(x), float(y), float(h)) for x, y, h in
                   zip(msg.robot_x, msg.robot_y, msg.robot_heading, strict=True))
    items = tuple((float(x), float(y)) for x, y in zip(msg.item_x, msg.item_y, strict=True))
    k = config.ray_count
    rays: list[tuple] = []
    if len(msg.ray_distance) == n * k and len(msg.ray_hit) == n * k and msg.arena_size > 0:
        for i in range(n):
            rays.append(tuple(
                (None, None) if msg.ray_hit[i * k + j] < 0 else
                (float(msg.ray_distance[i * k + j]),
                 'terrain' if msg.ray_hit[i * k + j] == 1 else 'rigid') for j in range(k)))
        show_rays = True
    else:
        rays = [()] * n
        show_rays = False
    centre = (0.5 * config.size, 0.5 * config.size)
    zone = (float(msg.zone_x), float(msg.zone_y)) if msg.arena_size > 0 else (-100.0, -100.0)
    layout = Layout(zone=zone, obstacles=tuple(
        (float(x), float(y)) for x, y in zip(msg.obstacle_x, msg.obstacle_y, strict=True)),
        items=items, robots=robots, assignment=tuple(range(n)))
    snap = render.Snapshot(
        iteration=int(msg.iteration), robot_types=tuple(msg.robot_types), robots=robots,
        items=items, assignment=tuple(range(n)), carrying=tuple(bool(c) for c in msg.carrying),
        done=tuple(bool(d) for d in msg.done), layout=layout,
        terrain=(float(msg.terrain_x), float(msg.terrain_y)) if msg.arena_size > 0 else centre,
        rays=tuple(rays), config=config)
    return snap, show_rays


def advice_lines(events: dict, width: int = 42) -> list[str]:  # noqa: ANN001 - AdviceEvents
    """Per robot, its last advice step in words, wrapped at `width` characters."""
    from preference_advice_ros.world.state import ACTION_NAMES

    lines = []
    for robot in sorted(events, key=lambda r: int(r.split('_')[1])):
        e = events[robot]
        action = ACTION_NAMES[e.action] if 0 <= e.action < len(ACTION_NAMES) else '-'
        lines.append(f'{robot} @{e.iteration} -> {action}')
        if not e.polled and not e.unavailable:
            lines.append('  own policy')
            continue
        parts = [f'{a} ({"accepted" if a in e.accepted else "skipped"})' for a in e.polled]
        parts += [f'{a} (unavailable)' for a in e.unavailable]
        line = '  asked'
        for k, part in enumerate(parts):
            part += ',' if k < len(parts) - 1 else ''
            if len(line) + 1 + len(part) > width and line.strip() != 'asked':
                lines.append(line)
                line = '   '
            line += ' ' + part
        lines.append(line)
    return lines


def draw_frame(fig, ax, msg, events: dict, trails: Sequence, prefix: str) -> None:  # noqa: ANN001
    """Draw one ArenaState and the robots' last advice onto `ax` (cleared first)."""
    snap, show_rays = snapshot_from_message(msg)
    ax.cla()
    for text in list(fig.texts):
        text.remove()
    render.draw(ax, snap, trails=trails, rays=show_rays,
                title=f'{prefix or "/"} team: run {msg.run}, iteration {msg.iteration}')
    positions = {f'robot_{i}': (x, y) for i, (x, y, _) in enumerate(snap.robots)}
    for robot, e in events.items():
        if robot not in positions:
            continue
        for adviser in e.polled:
            if adviser in positions:
                accepted = adviser in e.accepted
                (x0, y0), (x1, y1) = positions[robot], positions[adviser]
                ax.plot([x0, x1], [y0, y1], color='#2ca02c' if accepted else '#999999',
                        lw=1.5 if accepted else 0.8, ls='-' if accepted else '--', zorder=4)
    lines = advice_lines(events) or ['(no advice_events yet)']
    fig.text(0.69, 0.06, 'last advice\n' + '\n'.join(lines), fontsize=7, va='bottom',
             family='monospace')


class Viewer:
    """Subscribes to a team's arena_state and advice_events; keeps the latest of each."""

    def __init__(self, node, prefix: str) -> None:  # noqa: ANN001
        """Subscribe on `node` (an rclpy Node) under `prefix`."""
        from preference_advice_interfaces.msg import ArenaState

        from preference_advice_ros.nodes.conversions import ARENA_STATE_QOS

        self.node = node
        self.prefix = prefix.rstrip('/')
        self.latest = None
        self.received = 0
        self.events: dict = {}
        self.advised: set[str] = set()
        self.trails: list[list[tuple[float, float]]] = []
        self._run = None
        self._subscribed: set[str] = set()
        # Transient local: the arena as it is now, even when the world published it before
        # this subscription matched (a reset before the view joined).
        node.create_subscription(ArenaState, f'{self.prefix}/world/arena_state',
                                 self._on_state, ARENA_STATE_QOS)
        node.create_timer(DISCOVER_S, self.discover)
        self.discover()

    def discover(self) -> None:
        """Subscribe to every robot's advice_events under the prefix not subscribed yet."""
        from preference_advice_interfaces.msg import AdviceEvent

        for name, _ in self.node.get_topic_names_and_types():
            match = _EVENTS.match(name)
            if match and match['ns'] == self.prefix and name not in self._subscribed:
                self._subscribed.add(name)
                self.node.create_subscription(AdviceEvent, name, self._on_event, 10)

    def _on_event(self, msg) -> None:  # noqa: ANN001
        self.events[msg.advisee] = msg
        self.advised.add(msg.advisee)

    def _on_state(self, msg) -> None:  # noqa: ANN001
        if msg.run != self._run or len(self.trails) != len(msg.robot_x):
            self._run = msg.run
            self.trails = [[] for _ in msg.robot_x]
            self.events = {}
        for trail, x, y in zip(self.trails, msg.robot_x, msg.robot_y, strict=True):
            trail.append((float(x), float(y)))
        self.latest = msg
        self.received += 1


def _figure():  # noqa: ANN202
    fig, ax = plt.subplots(figsize=(9.0, 6.4))
    fig.subplots_adjust(left=0.07, right=0.68, bottom=0.08, top=0.93)
    return fig, ax


def parse(argv: Sequence[str]) -> argparse.Namespace:
    """The command line (after ROS arguments are removed)."""
    p = argparse.ArgumentParser(prog='preference-advice view', description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--prefix', default='', help='namespace prefix of the team (default /)')
    p.add_argument('--gif', metavar='OUT', help='record an animated GIF here (headless)')
    p.add_argument('--png-every', nargs=2, metavar=('N', 'OUT_DIR'),
                   help='write a PNG every N iterations into OUT_DIR (headless)')
    p.add_argument('--frames', type=int, default=0,
                   help='headless: stop after this many pictures (0: until --timeout or '
                        'Ctrl-C)')
    p.add_argument('--timeout', type=float, default=0.0,
                   help='stop after this many seconds (0: never)')
    p.add_argument('--interval', type=float, default=0.25,
                   help='seconds between redraws of the window and GIF frames (default 0.25)')
    p.add_argument('--dpi', type=int, default=80, help='resolution of GIF frames and PNGs')
    args = p.parse_args(list(argv))
    if args.png_every is not None:
        try:
            args.every = int(args.png_every[0])
        except ValueError:
            p.error(f'--png-every N must be an integer, got {args.png_every[0]!r}')
        if args.every < 1:
            p.error(f'--png-every N must be >= 1, got {args.every}')
        args.png_dir = Path(args.png_every[1])
    if args.gif is not None and Path(args.gif).suffix.lower() != '.gif':
        p.error(f'--gif must end in .gif, got {args.gif!r}')
    if args.frames < 0 or args.timeout < 0 or args.interval <= 0 or args.dpi < 10:
        p.error('--frames and --timeout must be >= 0, --interval > 0, --dpi >= 10')
    return args


class _Recorder:
    """What the headless modes write: GIF frames and PNGs."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.frames: list = []
        self.pngs: list[Path] = []
        self._last_bucket = None
        self._last_gif_msg = None
        if args.png_every is not None:
            args.png_dir.mkdir(parents=True, exist_ok=True)

    @property
    def pictures(self) -> int:
        return max(len(self.frames), len(self.pngs))

    def take(self, fig, ax, viewer: Viewer, due: bool) -> None:  # noqa: ANN001
        """Grab a GIF frame (when `due`) and a PNG (when a new multiple of N is passed)."""
        from PIL import Image

        from preference_advice_ros.atomic import atomic_write_bytes

        msg = viewer.latest
        if msg is None:
            return
        png_due = False
        if self.args.png_every is not None:
            bucket = (msg.run, msg.iteration // self.args.every)
            png_due = bucket != self._last_bucket
        gif_due = self.args.gif is not None and due and msg is not self._last_gif_msg
        if not (png_due or gif_due):
            return
        draw_frame(fig, ax, msg, viewer.events, viewer.trails, viewer.prefix)
        buffer = io.BytesIO()
        fig.savefig(buffer, format='png', dpi=self.args.dpi)
        if png_due:
            self._last_bucket = bucket
            path = self.args.png_dir / f'run{msg.run:04d}_iter{msg.iteration:06d}.png'
            atomic_write_bytes(path, buffer.getvalue())
            self.pngs.append(path)
        if gif_due:
            self._last_gif_msg = msg
            buffer.seek(0)
            self.frames.append(Image.open(buffer).convert('P', palette=Image.Palette.ADAPTIVE))

    def finish(self) -> str:
        """Write the GIF; what was written, in words."""
        from preference_advice_ros.atomic import atomic_write_bytes

        said = []
        if self.args.gif is not None:
            if self.frames:
                buffer = io.BytesIO()
                self.frames[0].save(buffer, format='GIF', save_all=True,
                                    append_images=self.frames[1:],
                                    duration=int(1000 * self.args.interval), loop=0)
                atomic_write_bytes(self.args.gif, buffer.getvalue())
                said.append(f'wrote {self.args.gif} ({len(self.frames)} frames)')
            else:
                said.append(f'no arena_state received: {self.args.gif} not written')
        if self.args.png_every is not None:
            said.append(f'wrote {len(self.pngs)} PNGs into {self.args.png_dir}')
        return '; '.join(said)


def main(args: Sequence[str] | None = None) -> int:
    """Watch the team until the window closes, --frames, --timeout or Ctrl-C.

    Returns:
        0 after a clean stop; 1 when headless and nothing was received; 2 on bad options,
        or a window asked for where there is no display.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node
    from rclpy.utilities import remove_ros_args

    from preference_advice_ros.nodes.running import Interrupts, cleanup_quietly, init_ros

    argv = list(sys.argv[1:] if args is None else args)
    options = parse(remove_ros_args(['view', *argv])[1:])
    headless = options.gif is not None or options.png_every is not None
    if not headless:
        if not (os.environ.get('DISPLAY') or os.environ.get('WAYLAND_DISPLAY')):
            print('view: no display (DISPLAY is unset); record headless with --gif OUT or '
                  '--png-every N OUT_DIR', file=sys.stderr)
            return 2
        try:
            plt.switch_backend('TkAgg')
        except (ImportError, RuntimeError) as error:
            print(f'view: no window can be opened here ({error}); record headless with '
                  '--gif OUT or --png-every N OUT_DIR', file=sys.stderr)
            return 2
    try:
        fig, ax = _figure()
    except Exception as error:  # noqa: BLE001 - Tk's TclError and the like: say it, exit 2
        print(f'view: cannot open a window ({type(error).__name__}: {error}); record '
              'headless with --gif OUT or --png-every N OUT_DIR', file=sys.stderr)
        return 2
    interrupts = Interrupts()
    error = init_ros(['view', *argv])
    if error:
        print(f'view: refused to start: {error}', file=sys.stderr)
        plt.close(fig)
        return 2
    node = viewer = None
    recorder = _Recorder(options) if headless else None
    why = ''
    try:
        node = Node('view_node')
        viewer = Viewer(node, options.prefix)
        start = time.monotonic()
        next_draw = start
        if not headless:
            plt.show(block=False)
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.02)
            now = time.monotonic()
            due = now >= next_draw
            if due:
                next_draw = now + options.interval
            if headless:
                recorder.take(fig, ax, viewer, due)
                if options.frames and recorder.pictures >= options.frames:
                    why = f'{options.frames} pictures'
                    break
            elif due:
                if not plt.fignum_exists(fig.number):
                    why = 'window closed'
                    break
                if viewer.latest is not None:
                    draw_frame(fig, ax, viewer.latest, viewer.events, viewer.trails,
                               viewer.prefix)
                fig.canvas.draw_idle()
                plt.pause(0.001)
            if options.timeout and now - start >= options.timeout:
                why = f'{options.timeout:g} s'
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        why = 'interrupted'
    finally:
        interrupts.quiet()
        cleanup_quietly([*([node.destroy_node] if node is not None else []),
                         rclpy.try_shutdown])
    code = 0
    if recorder is not None:
        heard = (f'{viewer.received} arena_state messages, advice_events of '
                 f'{len(viewer.advised)} robots' if viewer is not None else 'nothing')
        print(f'view: stopped ({why}) after {heard}: {recorder.finish()}')
        code = 0 if recorder.pictures else 1
    plt.close(fig)
    interrupts.ignore()
    return code


if __name__ == '__main__':
    sys.exit(main())


__all__ = ['Viewer', 'advice_lines', 'draw_frame', 'main', 'snapshot_from_message']
