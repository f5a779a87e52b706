"""`preference-advice render`: the arena top-down, like the paper's Fig. 1, and run GIFs.

    preference-advice render --seed 3 --out arena.png [--robots S-NR F-NR S-R F-R]
        [--gif traj.gif --steps 200 [--actions actions.txt | --action-seed 0]]

The PNG shows the walls, obstacles, rough terrain, target zone, items (in their robot's
colour), robots with heading, sensing rays and type label, and a legend. The GIF animates a
run with seeded random actions or actions read from a file (one line per iteration, one
action id per robot separated by spaces or commas, `-` for a done robot; or a JSON list of
lists with null). Files are written atomically (temp file, fsync, rename).
"""

from __future__ import annotations

import argparse
import io
import json
import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use('Agg')

import matplotlib.pyplot as plt  # noqa: E402 - the backend must be chosen first
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Circle, Patch, Rectangle  # noqa: E402

from preference_advice_ros.atomic import atomic_write_bytes  # noqa: E402
from preference_advice_ros.world.arena import ForagingArena, Snapshot  # noqa: E402
from preference_advice_ros.world.state import ROBOT_TYPES  # noqa: E402

_COLOURS = ('#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#17becf', '#e377c2',
            '#8c564b', '#bcbd22', '#7f7f7f')
_TERRAIN = '#c8a165'
_ZONE = '#2e8b57'


def robot_colour(i: int) -> str:
    """The colour of robot i (and of its item)."""
    return _COLOURS[i % len(_COLOURS)]


def draw(ax: Axes, snap: Snapshot, trails: Sequence[Sequence[tuple[float, float]]] | None
         = None, title: str | None = None, rays: bool = True, legend: bool = True) -> None:
    """Draw one moment of the arena onto `ax` (metres, x to the right, y up)."""
    c = snap.config
    size = c.size
    ax.set_xlim(-0.3, size + 0.3)
    ax.set_ylim(-0.3, size + 0.3)
    ax.set_aspect('equal')
    ax.set_facecolor('white')
    ax.add_patch(Rectangle((0, 0), size, size, fill=False, lw=4, ec='black', zorder=5))
    ax.add_patch(Circle(snap.terrain, 0.5 * c.terrain_diameter, fc=_TERRAIN, ec='#8b6b3d',
                        alpha=0.55, hatch='..', lw=1.5, zorder=1))
    zone = snap.layout.zone
    ax.add_patch(Circle(zone, 0.5 * c.zone_diameter, fc=_ZONE, alpha=0.18, ec=_ZONE, lw=2,
                        ls='--', zorder=1))
    ax.text(zone[0], zone[1] + 0.5 * c.zone_diameter + 0.12, 'target zone', ha='center',
            va='bottom', fontsize=8, color=_ZONE, zorder=6)
    for ox, oy in snap.layout.obstacles:
        ax.add_patch(Circle((ox, oy), 0.5 * c.obstacle_diameter, fc='#4d4d4d', ec='black',
                            zorder=2))
    owner = {item: robot for robot, item in enumerate(snap.assignment)}
    if trails:
        for i, trail in enumerate(trails):
            if len(trail) > 1:
                xs, ys = zip(*trail, strict=True)
                ax.plot(xs, ys, color=robot_colour(i), lw=1.2, alpha=0.7, zorder=3)
    for k, (ix, iy) in enumerate(snap.items):
        i = owner[k]
        ax.add_patch(Circle((ix, iy), 0.5 * c.item_diameter, fc=robot_colour(i), alpha=0.45,
                            ec=robot_colour(i), lw=1.5, zorder=3))
        if not snap.carrying[i]:
            ax.text(ix, iy, f'{i}', ha='center', va='center', fontsize=7, zorder=4)
    r = 0.5 * c.robot_diameter
    offsets = [(k - 0.5 * (c.ray_count - 1)) * c.ray_spacing for k in range(c.ray_count)]
    for i, (x, y, h) in enumerate(snap.robots):
        colour = robot_colour(i)
        if rays and not snap.done[i]:
            for off, (distance, kind) in zip(offsets, snap.rays[i], strict=False):
                reach = c.sensor_range if distance is None else distance
                end = (x + reach * math.cos(h + off), y + reach * math.sin(h + off))
                ax.plot([x, end[0]], [y, end[1]], color=colour, lw=0.7, alpha=0.5, ls=':',
                        zorder=3)
                if kind is not None:
                    ax.plot(*end, marker='x', ms=4, mew=1.2, zorder=6,
                            color='#8b6b3d' if kind == 'terrain' else 'black')
        ax.add_patch(Circle((x, y), r, fc=colour, ec='black', lw=1.0, zorder=7))
        ax.annotate('', xy=(x + 0.45 * math.cos(h), y + 0.45 * math.sin(h)), xytext=(x, y),
                    arrowprops=dict(arrowstyle='-|>', color=colour, lw=1.6,
                                    mutation_scale=10), zorder=7)
        state = ' (done)' if snap.done[i] else ' (carrying)' if snap.carrying[i] else ''
        ax.text(x + 0.15, y - 0.32, f'{i}: {snap.robot_types[i]}{state}', fontsize=7.5,
                color=colour, fontweight='bold', zorder=8,
                bbox=dict(boxstyle='round,pad=0.15', fc='white', ec='none', alpha=0.75))
    ax.set_xlabel('x (m)')
    ax.set_ylabel('y (m)')
    ax.set_xticks(range(0, int(size) + 1, 2))
    ax.set_yticks(range(0, int(size) + 1, 2))
    if title:
        ax.set_title(title, fontsize=10)
    if legend:
        handles = [
            Patch(fc='#4d4d4d', ec='black', label='obstacle (1 m)'),
            Patch(fc=_TERRAIN, ec='#8b6b3d', alpha=0.55, hatch='..',
                  label='rough terrain (4 m)'),
            Patch(fc=_ZONE, ec=_ZONE, alpha=0.3, ls='--', label='target zone (2 m)'),
            Patch(fc='#bbbbbb', ec='#777777', label="item (0.5 m), robot's colour"),
            Line2D([], [], marker='o', color='black', mfc='#dddddd', lw=0, markersize=5,
                   label='robot (0.125 m), arrow = heading'),
            Line2D([], [], color='#888888', ls=':', label='sensing rays (2 m)'),
            Line2D([], [], color='black', marker='x', lw=0, label='ray hit: rigid'),
            Line2D([], [], color='#8b6b3d', marker='x', lw=0, label='ray hit: terrain'),
        ]
        ax.legend(handles=handles, loc='upper left', bbox_to_anchor=(1.01, 1.0), fontsize=8,
                  frameon=False)


def _figure() -> tuple[Figure, Axes]:
    fig, ax = plt.subplots(figsize=(9.0, 6.4))
    fig.subplots_adjust(left=0.07, right=0.68, bottom=0.08, top=0.93)
    return fig, ax


def _title(snap: Snapshot, seed: int | None) -> str:
    seed_text = f'seed {seed}, ' if seed is not None else ''
    return f'Foraging arena ({seed_text}iteration {snap.iteration})'


def figure_bytes(snap: Snapshot, fmt: str = 'png', dpi: int = 150, seed: int | None = None,
                 trails: Sequence[Sequence[tuple[float, float]]] | None = None) -> bytes:
    """The picture of `snap` encoded as `fmt` (png, svg, pdf)."""
    fig, ax = _figure()
    try:
        draw(ax, snap, trails=trails, title=_title(snap, seed))
        buffer = io.BytesIO()
        fig.savefig(buffer, format=fmt, dpi=dpi)
        return buffer.getvalue()
    finally:
        plt.close(fig)


def render_rgb(snap: Snapshot, dpi: int = 80) -> np.ndarray:
    """The picture of `snap` as an RGB uint8 array [height, width, 3]."""
    fig, ax = _figure()
    try:
        draw(ax, snap, title=_title(snap, None))
        fig.canvas.draw()
        # matplotlib types a figure's canvas as the base class; this module chose Agg's.
        rgba = fig.canvas.buffer_rgba()  # type: ignore[attr-defined]
        return np.asarray(rgba)[..., :3].copy()
    finally:
        plt.close(fig)


def read_actions(path: str | Path, n_robots: int) -> list[list[int | None]]:
    """Read a run's actions (see the module docstring for the formats).

    Raises:
        ValueError: Naming the line (or entry) that is malformed.
    """
    text = Path(path).read_text(encoding='utf-8')
    rows: list[list[int | None]] = []
    if str(path).endswith('.json'):
        data = json.loads(text)
        if not isinstance(data, list):
            raise ValueError(f'{path}: expected a JSON list of per-iteration lists')
        raw_rows = [(k + 1, row) for k, row in enumerate(data)]
    else:
        raw_rows = []
        for k, line in enumerate(text.splitlines()):
            line = line.split('#', 1)[0].strip()
            if line:
                raw_rows.append((k + 1, line.replace(',', ' ').split()))
    for where, row in raw_rows:
        if not isinstance(row, list) or len(row) != n_robots:
            raise ValueError(f'{path}: entry {where} must hold {n_robots} actions, got {row!r}')
        parsed: list[int | None] = []
        for value in row:
            if value is None or value == '-':
                parsed.append(None)
                continue
            try:
                action = int(value)
            except (TypeError, ValueError):
                raise ValueError(f'{path}: entry {where}: {value!r} is not an action id') from None
            if not 0 <= action < ForagingArena.n_actions or isinstance(value, bool | float):
                raise ValueError(f'{path}: entry {where}: action {value!r} not in 0..3')
            parsed.append(action)
        rows.append(parsed)
    return rows


def render_gif(arena: ForagingArena, seed: int, path: str | Path, steps: int,
               actions: Sequence[Sequence[int | None]] | None = None, action_seed: int = 0,
               every: int = 1, dpi: int = 80, frame_ms: int = 80) -> int:
    """Animate a run from `arena.reset(seed)` into a GIF; returns the number of frames.

    Done robots get None; with `actions` given, an entry for a done robot is ignored.
    """
    from PIL import Image

    rng = np.random.default_rng(action_seed)
    arena.reset(seed)
    trails = [[(x, y)] for x, y, _ in arena.snapshot().robots]
    frames: list[Image.Image] = []

    fig, ax = _figure()

    def grab() -> None:
        snap = arena.snapshot()
        ax.cla()
        draw(ax, snap, trails=trails, title=_title(snap, seed), rays=True)
        buffer = io.BytesIO()
        fig.savefig(buffer, format='png', dpi=dpi)
        buffer.seek(0)
        frames.append(Image.open(buffer).convert('P', palette=Image.Palette.ADAPTIVE))

    try:
        grab()
        for t in range(steps):
            done = arena.done
            if actions is not None:
                if t >= len(actions):
                    break
                row = [None if done[i] else actions[t][i] for i in range(arena.n_robots)]
                if any(a is None for i, a in enumerate(row) if not done[i]):
                    raise ValueError(f'iteration {t + 1}: an active robot has no action')
            else:
                row = [None if done[i] else int(rng.integers(0, arena.n_actions))
                       for i in range(arena.n_robots)]
            result = arena.step(row)
            for i, (x, y, _) in enumerate(arena.snapshot().robots):
                trails[i].append((x, y))
            last = result.finished or result.truncated or t == steps - 1
            if (t + 1) % every == 0 or last:
                grab()
            if result.finished or result.truncated:
                break
    finally:
        plt.close(fig)
    buffer = io.BytesIO()
    frames[0].save(buffer, format='GIF', save_all=True, append_images=frames[1:],
                   duration=frame_ms, loop=0)
    atomic_write_bytes(path, buffer.getvalue())
    return len(frames)


def main(argv: Sequence[str] | None = None) -> int:
    """Draw the arena for a seed (PNG) and optionally animate a run (GIF)."""
    parser = argparse.ArgumentParser(prog='preference-advice render',
                                     description="Draw the foraging arena like the paper's "
                                                 'Fig. 1.')
    parser.add_argument('--seed', type=int, required=True, help='run seed (layout)')
    parser.add_argument('--out', default='arena.png',
                        help='picture file (.png, .svg or .pdf; default arena.png)')
    parser.add_argument('--robots', nargs='+', default=list(ROBOT_TYPES), choices=ROBOT_TYPES,
                        metavar='TYPE', help=f'robot types (default: {" ".join(ROBOT_TYPES)})')
    parser.add_argument('--dpi', type=int, default=150, help='resolution of the picture')
    parser.add_argument('--gif', help='also write an animated GIF of a run here')
    parser.add_argument('--steps', type=int, default=200, help='iterations in the GIF')
    parser.add_argument('--every', type=int, default=1, help='a GIF frame every N iterations')
    parser.add_argument('--actions', help='file of actions for the GIF (default: random)')
    parser.add_argument('--action-seed', type=int, default=0,
                        help='seed of the random actions for the GIF')
    args = parser.parse_args(None if argv is None else list(argv))
    if args.seed < 0:
        parser.error('--seed must be an integer >= 0')
    if args.steps < 0 or args.every < 1 or args.dpi < 10 or args.action_seed < 0:
        parser.error('--steps must be >= 0, --every >= 1, --dpi >= 10, --action-seed >= 0')
    fmt = Path(args.out).suffix.lower().lstrip('.')
    if fmt not in ('png', 'svg', 'pdf'):
        parser.error(f'--out must end in .png, .svg or .pdf, got {args.out!r}')
    if args.actions and not args.gif:
        parser.error('--actions needs --gif')
    with ForagingArena(args.robots) as arena:
        actions = None
        if args.actions:
            try:
                actions = read_actions(args.actions, arena.n_robots)
            except (OSError, ValueError) as error:
                parser.error(str(error))
        arena.reset(args.seed)
        atomic_write_bytes(args.out, figure_bytes(arena.snapshot(), fmt=fmt, dpi=args.dpi,
                                                seed=args.seed))
        print(f'wrote {args.out}')
        if args.gif:
            try:
                frames = render_gif(arena, args.seed, args.gif, args.steps, actions=actions,
                                    action_seed=args.action_seed, every=args.every)
            except ValueError as error:
                parser.error(str(error))
            print(f'wrote {args.gif} ({frames} frames)')
    return 0
