"""The units of work: one expert training, one trial of one condition.

A job is a small picklable description. `compute` runs it in whichever process it lands in
(this one, or a Dask worker on another host) and returns its outcome, result bytes included;
`store` then writes the outcome atomically in the client, so workers need no shared
filesystem and a finished job survives whatever happens to the rest of the suite. A trial
gets its experts' checkpoints as bytes (`expert_blobs`), not as paths. Progress goes
through a per-run callback, never per step.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import shutil
import socket
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from preference_advice_ros.atomic import atomic_write_bytes
from preference_advice_ros.core.checkpoint import (
    CheckpointError,
    CheckpointStore,
    verify_checkpoint,
)
from preference_advice_ros.core.seeding import derive
from preference_advice_ros.experiments import backends, loop, results
from preference_advice_ros.experiments.protocols import (
    BackendFactory,
    BackendStopped,
    ExpertRef,
    RobotSpec,
    TeamSpec,
)
from preference_advice_ros.experiments.specs import ConditionSpec, ExpertSpec

#: (job id, run index from 0, runs of the job, iterations of the run, robot-steps of the run)
Progress = Callable[[int, int, int, int, int], None]

EXPERT_META = 'meta.json'


@dataclass(frozen=True, slots=True)
class ExpertJob:
    """Train one robot alone without advice and keep snapshots of its learner.

    Attributes:
        ident: Job id (for progress).
        robot_type: The expert's type.
        trial: The trial whose experts these are, or None for one set per seed.
        seed: The training's seed (run layouts and the robot's rng derive from it).
        snapshots: After how many runs a checkpoint is written (the largest = runs trained).
        max_iterations: The iteration cap of the training runs.
        directory: Where the checkpoints and meta.json go.
        fingerprint: What must match for a cached training to be reused.
        learning: The effective learning sections the expert learns with.
        arena: The effective arena section it trains in.
        scratch: (host, folder) for its scratch files (`scratch_root`); None = the system's
            temporary folder.
    """

    ident: int
    robot_type: str
    trial: int | None
    seed: int
    snapshots: tuple[int, ...]
    max_iterations: int
    directory: str
    fingerprint: dict[str, Any]
    learning: dict[str, dict[str, Any]] = field(default_factory=dict)
    arena: dict[str, Any] = field(default_factory=dict)
    scratch: tuple[str, str] | None = None

    @property
    def runs(self) -> int:
        """Runs trained."""
        return max(self.snapshots)

    def label(self) -> str:
        """Text for the progress bar."""
        which = 'shared' if self.trial is None else f'trial {self.trial}'
        return f'expert {self.robot_type} {which}'


@dataclass(frozen=True, slots=True)
class TrialJob:
    """One trial of one computed condition.

    Attributes:
        ident: Job id (for progress).
        exp: The experiment the condition belongs to.
        condition: The condition (its own, not an alias).
        trial: Trial index from 0.
        seed: The trial seed.
        max_iterations: The iteration cap.
        experts: The frozen experts the robots may ask (cached checkpoints).
        path: The trial's result file.
        fingerprint: What must match for a kept trial to be reused.
        backend: The backend's name.
        learning: The effective learning sections every robot is built with.
        arena: The effective arena section the world is built with.
        backend_path: The backend's import path when it is registered by one (a Dask worker
            on another host finds it so); None = look `backend` up.
        scratch: (host, folder) for its scratch files (`scratch_root`); None = the system's
            temporary folder.
    """

    ident: int
    exp: int
    condition: ConditionSpec
    trial: int
    seed: int
    max_iterations: int
    experts: tuple[ExpertRef, ...]
    path: str
    fingerprint: dict[str, Any]
    backend: str
    learning: dict[str, dict[str, Any]] = field(default_factory=dict)
    arena: dict[str, Any] = field(default_factory=dict)
    backend_path: str | None = None
    scratch: tuple[str, str] | None = None

    @property
    def runs(self) -> int:
        """Runs of the trial."""
        return self.condition.runs

    def label(self) -> str:
        """Text for the progress bar."""
        return f'exp{self.exp} {self.condition.name} trial {self.trial}'

    def cost(self) -> int:
        """A rough relative cost for ordering (robots x runs), longest first."""
        return len(self.condition.robot_types) * self.condition.runs


#: The folder of an output folder that holds its jobs' scratch folders while they run.
SCRATCH = '.scratch'


def scratch_root(out: Path) -> tuple[str, str]:
    """(this host, DIR/.scratch): where the jobs of a suite writing `out` keep scratch files."""
    return (socket.gethostname(), os.path.join(os.path.abspath(out), SCRATCH))


@contextlib.contextmanager
def scratch_folder(job: ExpertJob | TrialJob, kind: str) -> Iterator[Path]:
    """A private folder for files a job must write to read back; removed when the block ends.

    A process killed in the block leaves it behind, so it is made where it is found again:
    under the suite's output folder when the job runs on the suite's host (`clear_scratch`
    empties that with the folder's lock held), else in the system's temporary folder named
    after this process, and removed by the next job on this host once the process is gone.
    """
    root = _scratch_here(job)
    prefix = f'padv-{kind}-'
    if root is None:
        remove_orphan_scratch()
        prefix += f'{os.getpid()}-'
    with tempfile.TemporaryDirectory(prefix=prefix, dir=root) as folder:
        yield Path(folder)


def _scratch_here(job: ExpertJob | TrialJob) -> str | None:
    if job.scratch is None or job.scratch[0] != socket.gethostname():
        return None
    folder = job.scratch[1]
    if not os.path.isdir(os.path.dirname(folder)):  # the output folder: not on this host
        return None
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError:
        return None
    return folder


def clear_scratch(todo: Sequence[ExpertJob | TrialJob]) -> None:
    """Remove the scratch folders of `todo`'s output folders, left by a killed run.

    Only while holding those folders' locks (`suite.lock`) and before or after every job ran.
    """
    host = socket.gethostname()
    for folder in sorted({j.scratch[1] for j in todo if j.scratch and j.scratch[0] == host}):
        shutil.rmtree(folder, ignore_errors=True)


def remove_orphan_scratch(folder: str | None = None) -> None:
    """Remove this user's `scratch_folder`s in the temporary folder whose process is gone."""
    base = Path(folder or tempfile.gettempdir())
    for path in base.glob('padv-*-*-*'):
        parts = path.name.split('-')
        if len(parts) != 4 or not parts[2].isdigit():
            continue
        try:
            if path.stat().st_uid != os.getuid():
                continue
            os.kill(int(parts[2]), 0)
        except ProcessLookupError:
            shutil.rmtree(path, ignore_errors=True)
        except OSError:  # gone already, or another user's live process
            continue


def expert_seed(seed: int, robot_type: str, trial: int | None) -> int:
    """The seed of an expert training (per trial or shared by every trial)."""
    if trial is None:
        return derive(seed, 'expert', robot_type)
    return derive(seed, 'expert', robot_type, 'trial', trial)


def expert_directory(out: Path, robot_type: str, trial: int | None) -> Path:
    """DIR/experts/<type>/trial_<t>/ (or shared/)."""
    return out / 'experts' / robot_type / ('shared' if trial is None else f'trial_{trial:03d}')


def snapshot_store(directory: str | Path) -> CheckpointStore:
    """An expert training's snapshots: <directory>/runs_<n>.ckpt, every one kept."""
    return CheckpointStore(directory, 'runs_', digits=3)


def snapshot_path(directory: str | Path, runs: int) -> Path:
    """The checkpoint of an expert after `runs` runs."""
    return snapshot_store(directory).path(runs)


def expert_status(job: ExpertJob) -> results.Kept:
    """Whether a finished training of `job` is on disk, intact (checksums) and matching.

    meta.json is written last, so a training without it is missing, not corrupt.
    """
    meta = Path(job.directory) / EXPERT_META
    kept = results.read_checked(meta)
    if kept.state != 'ok':
        return kept
    data = kept.data or {}  # read: 'ok' has data
    if data.get('fingerprint') != job.fingerprint:
        return results.Kept('other', kept.data, 'made with other arguments',
                            data.get('fingerprint'))
    for runs in job.snapshots:
        path = snapshot_path(job.directory, runs)
        try:
            verify_checkpoint(path)
        except CheckpointError as error:
            return results.Kept('corrupt', None, str(error).removeprefix(f'{path}: '))
    return kept


def expert_cached(job: ExpertJob) -> bool:
    """Whether a matching, intact finished training is on disk."""
    return expert_status(job).state == 'ok'


def expert_ref(job: ExpertJob, spec: ExpertSpec) -> ExpertRef:
    """The reference a trial gets to the snapshot `spec` of training `job`."""
    return ExpertRef(spec.name, spec.robot_type, spec.runs,
                     str(snapshot_path(job.directory, spec.runs)), job.seed)


def compute_expert(job: ExpertJob, progress: Progress | None = None) -> dict[str, Any]:
    """Train the expert (embedded) and return its snapshots' bytes; nothing is written here.

    Returns:
        The outcome: kind, snapshots ({runs: checkpoint bytes}), meta, robot_steps, seconds,
        cpu_seconds.
    """
    start, cpu = time.perf_counter(), time.process_time()
    names = ('robot_0',)
    spec = TeamSpec((0, f'expert_{job.robot_type}', -1 if job.trial is None else job.trial),
                    (RobotSpec('robot_0', job.robot_type, 'none', loop.robot_seed(job.seed, 0),
                               ()),), (), job.max_iterations, job.learning, job.arena)
    world = backends.make_arena(spec.robot_types, job.max_iterations, job.arena)
    team = backends.EmbeddedTeam(spec, world.n_states, world.n_actions)
    agent = team.agents[0]
    wanted = set(job.snapshots)
    blobs: dict[int, bytes] = {}
    # The learner writes its checkpoints to files: a private scratch folder, read back.
    with scratch_folder(job, 'expert') as scratch:
        snapshots = snapshot_store(scratch)

        def on_run(run: int, record: loop.RunRecord) -> None:
            if run + 1 in wanted:
                blobs[run + 1] = snapshots.save(agent, run + 1).read_bytes()
            if progress is not None:
                progress(job.ident, run, job.runs, record.iterations, record.robot_steps)

        try:
            records = loop.run_trial(team, world, job.seed, job.runs, names, False, on_run)
        finally:
            team.close()
            world.close()
    seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
    steps = sum(r.robot_steps for r in records)
    meta = {'fingerprint': job.fingerprint, 'iterations': [r.iterations for r in records],
            'robot_steps': steps, 'seconds': seconds, 'cpu_seconds': cpu}
    return {'kind': 'expert', 'snapshots': blobs, 'meta': meta, 'robot_steps': steps,
            'seconds': seconds, 'cpu_seconds': cpu}


def run_expert(job: ExpertJob, progress: Progress | None = None) -> dict[str, Any]:
    """Train the expert and write its snapshots and meta.json here (`compute` + `store`)."""
    return store(job, compute_expert(job, progress))


def team_spec(job: TrialJob) -> TeamSpec:
    """The team of a trial: robot i seeded from the trial seed, advisers as the condition."""
    condition = job.condition
    robots = tuple(
        RobotSpec(name, robot_type, condition.mechanism, loop.robot_seed(job.seed, i),
                  condition.advisers_of(i))
        for i, (name, robot_type) in enumerate(zip(condition.robot_names(),
                                                   condition.robot_types, strict=True)))
    return TeamSpec((job.exp, condition.name, job.trial), robots, job.experts,
                    job.max_iterations, condition.apply_learning(job.learning), job.arena,
                    condition.corrupt)


def compute_trial(job: TrialJob, progress: Progress | None = None,
                  factory: BackendFactory | None = None) -> dict[str, Any]:
    """Run one trial with its backend and return its result file's content (not written).

    Args:
        job: The trial.
        progress: Receives each finished run.
        factory: The backend to use (a caller's object); None = the one `job.backend` names.

    Returns:
        The outcome: kind, data (the trial file's content), robot_steps, seconds, cpu_seconds.
    """
    start, cpu = time.perf_counter(), time.process_time()
    factory = factory or backends.get_backend(job.backend, job.backend_path)
    team, world = factory(team_spec(job))
    callback = None
    if progress is not None:
        def callback(run: int, record: loop.RunRecord) -> None:
            progress(job.ident, run, job.runs, record.iterations, record.robot_steps)
    try:
        records = loop.run_trial(team, world, job.seed, job.runs, job.condition.robot_names(),
                                 job.condition.has_advice, callback)
    finally:
        team.close()
        world.close()
    seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
    data = results.trial_data(job.fingerprint, records, seconds, job.backend, cpu)
    return {'kind': 'trial', 'data': data, 'robot_steps': data['robot_steps'],
            'seconds': seconds, 'cpu_seconds': cpu}


def run_trial_job(job: TrialJob, progress: Progress | None = None,
                  factory: BackendFactory | None = None) -> dict[str, Any]:
    """Run one trial here and write its result file (`compute` + `store`)."""
    return store(job, compute_trial(job, progress, factory))


def store(job: ExpertJob | TrialJob, outcome: dict[str, Any]) -> dict[str, Any]:
    """Write a computed job's files atomically (in the client); return its summary.

    An expert's snapshots go first and meta.json last, so a training is never taken as
    finished before all of it is on disk.
    """
    if isinstance(job, ExpertJob):
        for runs, blob in sorted(outcome['snapshots'].items()):
            atomic_write_bytes(snapshot_path(job.directory, runs), blob)
        results.write_checked_json(Path(job.directory) / EXPERT_META, outcome['meta'])
    else:
        results.write_checked_json(Path(job.path), outcome['data'])
    return {k: outcome[k] for k in ('robot_steps', 'seconds', 'cpu_seconds')}


class JobError(RuntimeError):
    """A job failed; the message names the job and the original error."""


def compute(job: ExpertJob | TrialJob, progress: Progress | None = None,
            factory: BackendFactory | None = None,
            expert_blobs: Sequence[bytes] | None = None) -> dict[str, Any]:
    """Run a job of either kind and return its outcome (for `store`); nothing is written.

    Args:
        job: The job.
        progress: Receives each finished run.
        factory: A trial's backend (see `compute_trial`).
        expert_blobs: The checkpoints of `job.experts`, in order, as bytes (a worker on
            another host has no access to the client's files); None = read their paths.

    Raises:
        JobError: Naming the job, when it fails for any reason but an interrupt.
    """
    try:
        if isinstance(job, ExpertJob):
            return compute_expert(job, progress)
        if expert_blobs is None:
            return compute_trial(job, progress, factory)
        with scratch_folder(job, 'experts') as scratch:
            refs = []
            for i, (ref, blob) in enumerate(zip(job.experts, expert_blobs, strict=True)):
                path = scratch / f'expert_{i}.ckpt'
                path.write_bytes(blob)
                refs.append(dataclasses.replace(ref, path=str(path)))
            local = dataclasses.replace(job, experts=tuple(refs))
            return compute_trial(local, progress, factory)
    except BackendStopped:
        raise  # an interrupt, not a failure
    except Exception as error:
        raise JobError(f'{job.label()} failed: {type(error).__name__}: {error}') from error


def execute(job: ExpertJob | TrialJob, progress: Progress | None = None,
            factory: BackendFactory | None = None) -> dict[str, Any]:
    """Run a job here and write its files (`compute` + `store`); return its summary.

    Raises:
        JobError: Naming the job, when it fails for any reason but an interrupt.
    """
    return store(job, compute(job, progress, factory))
