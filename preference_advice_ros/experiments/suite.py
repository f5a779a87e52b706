"""The suite: which jobs to run, running them across cores, then the result files.

`run_suite` plans the jobs of the selected experiments (expert trainings first, then the
trials of every computed condition), skips every job whose result is already on disk with a
matching fingerprint, runs the rest in a process pool (or in this process with one job), and
finally writes runs.csv / relevance.csv / figures of every experiment, report.md and
manifest.json. Each trial's result depends only on its seed, never on the number of workers
or the order in which trials finish.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import json
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

from preference_advice_ros.experiments import backends, executor, jobs, results
from preference_advice_ros.experiments.loop import trial_seed
from preference_advice_ros.experiments.options import (
    OutputError,
    ResultsConflict,
    SuiteResult,
)
from preference_advice_ros.experiments.options import (
    Plan as Plan,  # re-exported, with SuiteOptions: the suite's callers name them here
)
from preference_advice_ros.experiments.options import (
    SuiteInterrupted as SuiteInterrupted,  # re-exported: the coordinator imports it here
)
from preference_advice_ros.experiments.options import (
    SuiteOptions as SuiteOptions,
)
from preference_advice_ros.experiments.protocols import BackendFactory
from preference_advice_ros.experiments.specs import (
    ConditionSpec,
    ExperimentSpec,
    build_experiments,
    figure_sources,
    resolve,
)
from preference_advice_ros.profiles import Configuration


def config_digest(config: Configuration) -> str:
    """SHA-256 of the effective values that change results (canonical JSON)."""
    text = json.dumps(config.result_values(), sort_keys=True, separators=(',', ':'))
    return hashlib.sha256(text.encode()).hexdigest()


def package_version() -> str:
    """The installed version of preference_advice_ros (or 'unknown')."""
    try:
        return metadata.version('preference_advice_ros')
    except metadata.PackageNotFoundError:
        return 'unknown'


def plan(options: SuiteOptions, specs: dict[int, ExperimentSpec] | None = None,
         conditions: Sequence[tuple[int, str]] | None = None, first_ident: int = 0) -> Plan:
    """Plan every job the selected experiments need.

    Args:
        options: What to run; `options.configuration()` builds every robot and world.
        specs: The experiments (default: `build_experiments(options.settings)`); the
            divergence study adds its control conditions here.
        conditions: Only these (experiment, condition) pairs (default: every condition of
            `options.experiments`, and the conditions their figures need).
        first_ident: The first job id (plans run together need distinct ids).

    Raises:
        ValueError: On an unknown experiment number.
    """
    settings = options.settings
    config = options.configuration()
    specs = build_experiments(settings) if specs is None else specs
    for number in options.experiments:
        if number not in specs:
            raise ValueError(f'unknown experiment {number}; there are experiments '
                             f'{min(specs)}-{max(specs)}')
    version = package_version()
    learning, arena = config.learning(), config.section('arena')
    computed: dict[tuple[int, str], ConditionSpec] = {}
    if conditions is None:
        conditions = []
        for number in options.experiments:
            conditions += [(number, c.name) for c in specs[number].conditions]
            conditions += list(figure_sources(number))
    for exp, name in conditions:
        src_exp, condition = resolve(specs, exp, name)
        computed[(src_exp, condition.name)] = condition

    # Snapshot levels per type over all five experiments, so a training does not depend on
    # which experiments were selected this time.
    levels: dict[str, set[int]] = {}
    for spec in specs.values():
        for condition in spec.conditions:
            for expert in condition.experts:
                levels.setdefault(expert.robot_type, set()).add(expert.runs)

    scratch = jobs.scratch_root(options.out)
    ident = first_ident
    expert_jobs: dict[tuple[str, int | None], jobs.ExpertJob] = {}
    trial_jobs: dict[tuple[int, str, int], jobs.TrialJob] = {}
    needs: dict[int, set[tuple[str, int | None]]] = {}
    for (exp, name), condition in computed.items():
        for trial in range(settings.trials):
            refs = []
            deps = set()
            for expert in condition.experts:
                which = trial if settings.experts_per == 'trial' else None
                key = (expert.robot_type, which)
                if key not in expert_jobs:
                    seed = jobs.expert_seed(settings.seed, expert.robot_type, which)
                    snapshots = tuple(sorted(levels[expert.robot_type]))
                    expert_jobs[key] = jobs.ExpertJob(
                        ident, expert.robot_type, which, seed, snapshots,
                        settings.max_iterations,
                        str(jobs.expert_directory(options.out, expert.robot_type, which)),
                        {'robot_type': expert.robot_type, 'seed': seed,
                         'snapshots': list(snapshots), 'max_iterations': settings.max_iterations,
                         'config': config.result_values('none'), 'version': version},
                        learning, arena, scratch)
                    ident += 1
                refs.append(jobs.expert_ref(expert_jobs[key], expert))
                deps.add(key)
            seed = trial_seed(settings.seed, exp, name, trial)
            fingerprint = {
                'exp': exp, 'condition': name, 'trial': trial, 'seed': settings.seed,
                'trial_seed': seed, 'runs': condition.runs,
                'max_iterations': settings.max_iterations,
                'robot_types': list(condition.robot_types), 'mechanism': condition.mechanism,
                'peers_advise': condition.peers_advise,
                'experts': [[r.name, r.seed, r.runs] for r in refs],
                # Keyed on the effective values this condition depends on, not on files.
                'config': config.result_values(condition.mechanism), 'version': version,
                **condition.fingerprint_extra(),  # corrupted advisers, a budget (exps 6, 7)
            }
            trial_jobs[(exp, name, trial)] = jobs.TrialJob(
                ident, exp, condition, trial, seed, settings.max_iterations, tuple(refs),
                str(results.trial_path(options.out, exp, name, trial)), fingerprint,
                options.backend, learning, arena, backends.import_path(options.backend),
                scratch)
            needs[ident] = deps
            ident += 1
    return Plan(specs, expert_jobs, trial_jobs, needs)


# ---------------------------------------------------------------------------------------------
# Running jobs.


def _signature(job: jobs.ExpertJob | jobs.TrialJob) -> tuple[object, ...]:
    """Jobs with one signature have the same expected robot-steps run by run."""
    if isinstance(job, jobs.ExpertJob):
        return ('expert', job.robot_type, job.max_iterations)
    return ('trial', job.exp, job.condition.name, job.max_iterations)


def _robots(job: jobs.ExpertJob | jobs.TrialJob) -> int:
    return 1 if isinstance(job, jobs.ExpertJob) else len(job.condition.robot_types)


class _Progress:
    """The progress bar, in robot-steps: its ETA weighs every job by what it will cost.

    Runs differ ten-fold in length (early runs reach the cap, late ones are short), so the
    bar's total is the robot-steps done plus the expected robot-steps of every run still to
    do: the mean of that run of finished or kept jobs of the same condition, else the mean
    robot-steps per robot of that run in any condition times the robots, else the cap. The
    total is re-estimated as runs finish.
    """

    def __init__(self, todo: Sequence[jobs.ExpertJob | jobs.TrialJob], enabled: bool,
                 known: Sequence[tuple[jobs.ExpertJob | jobs.TrialJob, list[int]]] = ()
                 ) -> None:
        """Plan the bar over `todo`, calibrated by `known` (kept jobs, steps of each run)."""
        self.bar = None
        self.start = time.perf_counter()
        self.iterations = 0
        self.steps = 0
        self.runs_done = 0
        self.total_runs = sum(job.runs for job in todo)
        self.labels = {job.ident: job.label() for job in todo}
        self.jobs = {job.ident: job for job in todo}
        self.next_run = {job.ident: 0 for job in todo}
        # Runs still to do, counted per signature and run index: the ETA is then a sum over
        # signatures x runs, not over every run of the suite (124,500 at paper scale, which
        # cost the client a fifth of a core when summed every second).
        self.pending: dict[tuple[object, ...], list[int]] = {}
        self.example: dict[tuple[object, ...], jobs.ExpertJob | jobs.TrialJob] = {}
        for job in todo:
            counts = self.pending.setdefault(_signature(job), [])
            counts.extend([0] * (job.runs - len(counts)))
            for run in range(job.runs):
                counts[run] += 1
            self.example.setdefault(_signature(job), job)
        self.by_signature: dict[tuple[object, ...], dict[int, list[int]]] = {}
        self.per_robot: dict[int, list[float]] = {}
        self.estimated_at = time.perf_counter()
        for job, steps in known:
            for run, value in enumerate(steps):
                self.learn(job, run, value)
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=max(int(self.remaining()), 1), unit=' robot-steps',
                            unit_scale=True, dynamic_ncols=True, smoothing=0.05,
                            file=sys.stderr)

    def learn(self, job: jobs.ExpertJob | jobs.TrialJob, run: int, steps: int) -> None:
        """Record that run `run` of a job like `job` took `steps` robot-steps."""
        cell = self.by_signature.setdefault(_signature(job), {}).setdefault(run, [0, 0])
        cell[0] += steps
        cell[1] += 1
        robot = self.per_robot.setdefault(run, [0.0, 0])
        robot[0] += steps / _robots(job)
        robot[1] += 1

    def _expected(self, job: jobs.ExpertJob | jobs.TrialJob, run: int) -> float:
        cell = self.by_signature.get(_signature(job), {}).get(run)
        if cell:
            return cell[0] / cell[1]
        robot = self.per_robot.get(run)
        if robot:
            return robot[0] / robot[1] * _robots(job)
        return float(job.max_iterations * _robots(job))

    def remaining(self) -> float:
        """The expected robot-steps of every run still to do."""
        return sum(n * self._expected(self.example[signature], run)
                   for signature, counts in self.pending.items()
                   for run, n in enumerate(counts) if n)

    def _estimate(self) -> None:
        if self.bar is None:
            return
        remaining = self.remaining()
        self.bar.total = max(int(self.steps + remaining), self.steps, 1)
        self.estimated_at = time.perf_counter()

    def update(self, ident: int, run: int, runs: int, iterations: int, steps: int) -> None:
        self.iterations += iterations
        self.steps += steps
        job = self.jobs.get(ident)
        if job is not None:
            first = self.next_run[ident]
            # A job rerun after its worker died reports its first runs again: they are
            # work done (robot-steps), not runs done.
            if run + 1 > first:
                self.learn(job, run, steps)
                self.runs_done += run + 1 - first
                counts = self.pending[_signature(job)]
                for done in range(first, run + 1):
                    counts[done] -= 1
                self.next_run[ident] = run + 1
        else:
            self.runs_done += 1
        if self.bar is None:
            return
        elapsed = max(time.perf_counter() - self.start, 1e-9)
        if time.perf_counter() - self.estimated_at > 1.0:
            self._estimate()
        self.bar.set_description(f'{self.labels.get(ident, "?")} run {run + 1}/{runs}',
                                 refresh=False)
        self.bar.set_postfix_str(f'run {self.runs_done}/{self.total_runs}, '
                                 f'{self.iterations / elapsed:,.0f} it/s', refresh=False)
        self.bar.update(steps)

    def close(self) -> None:
        if self.bar is not None:
            self._estimate()
            self.bar.close()


def run_suite(options: SuiteOptions,
              on_message: Callable[[str], None] | None = None) -> SuiteResult:
    """Run (or continue) the selected experiments and write their results.

    Args:
        options: What to run.
        on_message: Receives one-line status messages (default: print to stderr).

    Raises:
        SuiteInterrupted: On Ctrl-C, after stopping the workers.
        ValueError: On bad options.
    """
    say = on_message or (lambda text: print(text, file=sys.stderr))
    start = time.perf_counter()
    if options.jobs < 1:
        raise ValueError(f'--jobs must be >= 1, got {options.jobs}')
    if options.factory is None:
        backends.get_backend(options.backend)  # fail early, naming the problem
    check_backend(options.backend, options.jobs, options.factory, options.scheduler)
    if options.scheduler and options.factory is None:
        executor.check_scheduler(options.scheduler)  # refused before --out is touched
    with executor.sigterm_as_interrupt(), _lock(options.out):
        return _run_locked(options, say, start)


def check_backend(backend: str, n_jobs: int, factory: BackendFactory | None,
                  scheduler: str | None) -> None:
    """Refuse a backend that Dask workers could not find.

    Raises:
        ValueError: If it is registered as a callable and the jobs would run on workers.
    """
    if factory is None and (n_jobs > 1 or scheduler) \
            and not backends.is_picklable_backend(backend):
        raise ValueError(f'backend {backend!r} is registered as a callable, which worker '
                         "processes cannot find; register it by import path ('module:"
                         "function') or use --jobs 1")


def prepare_out(out: Path) -> None:
    """Make the output folder, or say in one line why `out` cannot be one.

    Raises:
        OutputError: If it is a file, under a file, or cannot be created or written.
    """
    try:
        if out.exists() and not out.is_dir():
            raise OutputError(f'--out {out} is a file, not a folder')
        out.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        parent = next((p for p in out.parents if p.exists() and not p.is_dir()), out.parent)
        raise OutputError(f'--out {out}: {parent} is a file, not a folder') from None
    except OSError as error:
        if error.errno == errno.ENAMETOOLONG:  # longer than PATH_MAX, or a name than NAME_MAX
            shown = str(out) if len(str(out)) <= 80 else f'{str(out)[:60]}...'
            raise OutputError(f'--out {shown} ({len(str(out))} characters) cannot be a folder '
                              f'here: {error.strerror}') from None
        raise OutputError(f'--out {out} cannot be created: {error.strerror}') from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise OutputError(f'--out {out} is not writable')


@contextlib.contextmanager
def _lock(out: Path) -> Iterator[None]:
    """Hold DIR/.lock so that two suites never write the same folder at once.

    Raises:
        OutputError: If `out` cannot be an output folder (see `prepare_out`).
        ValueError: If another process holds the folder.
    """
    prepare_out(out)
    path = out / '.lock'
    try:
        handle = open(path, 'a+', encoding='utf-8')  # held, and locked, for the whole run
    except OSError as error:
        if error.errno in (errno.ENOSPC, errno.EDQUOT):
            raise
        raise OutputError(f'--out {out} is not writable: {error.strerror}') from None
    try:
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            owner = handle.read().strip() or 'another process'
            raise ValueError(f'{out} is in use by another `preference-advice experiments` '
                             f'({owner}); wait for it or use another --out') from None
        handle.seek(0)
        handle.truncate()
        handle.write(f'pid {os.getpid()}\n')
        handle.flush()
        _remove_stale_temp_files(out)
        yield
    finally:
        handle.close()  # releases the lock


#: Held by every writer of an output folder (the suite and the divergence study).
lock = _lock


def _remove_stale_temp_files(out: Path) -> None:
    """Temp files of writes that a kill interrupted (only safe while holding the lock)."""
    for pattern in ('exp*/trials/*/.*.tmp', 'experts/*/*/.*.tmp', 'exp*/.*.tmp', '.*.tmp'):
        for path in out.glob(pattern):
            with contextlib.suppress(OSError):
                path.unlink()


@dataclass
class Execution:
    """What `run_plans` did: jobs run now and kept, robot-steps and CPU time computed."""

    computed: int
    kept: int
    robot_steps: int
    cpu_seconds: float


def _differences(kept: dict[str, Any] | None, wanted: dict[str, Any],
                 prefix: str = '') -> list[str]:
    """'key: kept -> wanted' for every leaf of two fingerprints that differs."""
    kept = kept if isinstance(kept, dict) else {}
    out = []
    for key in sorted(set(kept) | set(wanted), key=str):
        a, b = kept.get(key), wanted.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            out += _differences(a, b, f'{prefix}{key}.')
        elif a != b and key not in ('trial_seed', 'experts'):  # both follow from the seed
            out.append(f'{prefix}{key}: {a!r} -> {b!r}')
    return out


def _conflict(where: str, names: list[str], differences: list[str]) -> ResultsConflict:
    shown = '; '.join(differences[:4]) + ('; ...' if len(differences) > 4 else '')
    return ResultsConflict(
        f'{where} holds {len(names)} result(s) made with other arguments ({shown}; kept -> '
        f'now); nothing was replaced. Rerun with the arguments they were made with to '
        f'continue, use another --out, or add --overwrite to replace them')


def run_plans(plans: Sequence[Plan], n_jobs: int, backend: str, progress_bar: bool,
              say: Callable[[str], None], where: str,
              factory: BackendFactory | None = None, scheduler: str | None = None,
              overwrite: bool = False) -> Execution:
    """Run every job of `plans` not already on disk (experts first), on one executor.

    A kept file that is corrupt or fails its checksum is recomputed, said in one line; one
    made with other arguments is refused unless `overwrite`.

    Args:
        plans: Plans with distinct job ids (`plan(..., first_ident=...)`).
        n_jobs: Worker processes.
        backend: The backend's name (it may cap the workers).
        progress_bar: Show the progress bar.
        say: Receives one-line status messages.
        where: The output folder, for the messages.
        factory: A caller's backend object (`SuiteOptions.factory`): the jobs then run in
            this process with it.
        scheduler: A running Dask scheduler to run the jobs on (None: a LocalCluster).
        overwrite: Replace results made with other arguments.

    Raises:
        SuiteInterrupted: On Ctrl-C or SIGTERM, after stopping the workers.
        ResultsConflict: If results made with other arguments are in the way.
    """
    todo: list[jobs.ExpertJob | jobs.TrialJob] = []
    kept = 0
    needs: dict[int, set[int]] = {}
    others: list[str] = []
    differences: list[str] = []
    # An expert's fingerprint holds its seed derived from --seed: listed after the trials'
    # differences, which name the argument as the user gave it.
    derived: list[str] = []
    known: list[tuple[jobs.ExpertJob | jobs.TrialJob, list[int]]] = []

    def kept_or_todo(job: jobs.ExpertJob | jobs.TrialJob, status: Any, folder: str, name: str,
                     again: str, iterations: list[int] | None) -> bool:
        """Keep a job's valid file (True), else queue the job, saying why (False)."""
        nonlocal kept
        if status.state == 'ok':
            kept += 1
            known.append((job, iterations or []))
            return True
        if status.state == 'corrupt':
            say(f'{name}: {status.reason}; {again}')
        elif status.state == 'other':
            others.append(folder)
            into = derived if isinstance(job, jobs.ExpertJob) else differences
            into += _differences(status.fingerprint, job.fingerprint)
        todo.append(job)
        return False

    for the_plan in plans:
        expert_ident = {}
        pending_experts = set()
        for key, job in the_plan.expert_jobs.items():
            expert_ident[key] = job.ident
            status = jobs.expert_status(job)
            iterations = (list((status.data or {}).get('iterations', []))
                          if status.state == 'ok' else None)
            if not kept_or_todo(job, status, job.directory, f'{job.label()} in {job.directory}',
                                'retraining it', iterations):
                pending_experts.add(job.ident)
        trials = sorted(the_plan.trial_jobs.values(), key=lambda j: (-j.cost(), j.ident))
        for trial in trials:
            status = results.check_trial(Path(trial.path), trial.fingerprint)
            iterations = ([run[5] for run in (status.data or {})['runs']]
                          if status.state == 'ok' else None)
            kept_or_todo(trial, status, trial.path, trial.path, 'recomputing it', iterations)
        for ident, deps in the_plan.needs.items():
            needs[ident] = {expert_ident[k] for k in deps if expert_ident[k] in pending_experts}
    if others:
        differences = list(dict.fromkeys(differences + derived))
        if not overwrite:
            raise _conflict(where, others, differences)
        say(f'--overwrite: replacing {len(others)} result(s) in {where} made with other '
            f'arguments')
    if kept:
        say(f'{kept} job(s) already complete in {where}, {len(todo)} to run')
    progress = _Progress(todo, progress_bar, known)
    done = Execution(0, kept, 0, 0.0)

    def on_done(job: jobs.ExpertJob | jobs.TrialJob, outcome: dict[str, Any]) -> None:
        summary = jobs.store(job, outcome)
        done.computed += 1
        done.robot_steps += summary['robot_steps']
        done.cpu_seconds += summary['cpu_seconds']

    # What a killed run left; the callers hold every output folder's lock.
    planned: list[jobs.ExpertJob | jobs.TrialJob] = []
    for the_plan in plans:
        planned.extend(the_plan.expert_jobs.values())
        planned.extend(the_plan.trial_jobs.values())
    jobs.clear_scratch(planned)
    try:
        workers = backends.max_jobs(backend, n_jobs)
        executor.run_jobs(todo, needs, workers, progress.update, on_done, factory, scheduler)
    finally:
        progress.close()
        jobs.clear_scratch(planned)
    return done


def _run_locked(options: SuiteOptions, say: Callable[[str], None],
                start: float) -> SuiteResult:
    the_plan = plan(options)
    done = run_plans([the_plan], options.jobs, options.backend, options.progress, say,
                     str(options.out), options.factory, options.scheduler, options.overwrite)
    compute_seconds = time.perf_counter() - start

    files: list[Path] = []
    if options.outputs:
        from preference_advice_ros.experiments import outputs

        files = outputs.write_outputs(options, the_plan)
        seconds = time.perf_counter() - start
        manifest = manifest_data(options, the_plan, done.computed, done.kept,
                                 done.robot_steps, done.cpu_seconds, compute_seconds, seconds)
        manifest_path = options.out / 'manifest.json'
        results.atomic_write_json(manifest_path, manifest)
        files.append(manifest_path)
    seconds = time.perf_counter() - start
    return SuiteResult(done.computed, done.kept, done.robot_steps, seconds, files)


def _git_commit() -> dict[str, Any]:
    root = Path(__file__).resolve().parents[2]
    try:
        commit = subprocess.run(['git', 'rev-parse', 'HEAD'], cwd=root, capture_output=True,
                                text=True, timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(['git', 'status', '--porcelain', '--untracked-files=no'],
                               cwd=root, capture_output=True, text=True, timeout=10,
                               check=True).stdout.strip() != ''
        return {'commit': commit, 'dirty': dirty}
    except (OSError, subprocess.SubprocessError):
        return {'commit': None, 'dirty': None}


def _versions() -> dict[str, str]:
    out = {'python': platform.python_version(), 'preference_advice_ros': package_version()}
    for name in ('numpy', 'scipy', 'matplotlib', 'pybullet', 'tqdm', 'PyYAML'):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = 'not installed'
    return out


def manifest_data(options: SuiteOptions, the_plan: Plan, computed: int, kept: int,
                  steps: int, cpu_seconds: float, compute_seconds: float,
                  seconds: float) -> dict[str, Any]:
    """manifest.json: arguments, seeds, versions, git commit, wall time, throughput."""
    return {
        'argv': list(options.argv),
        'experiments': list(options.experiments),
        'settings': options.settings.as_dict(),
        'statistics': {k: getattr(options.stats, k) for k in options.stats.__slots__},
        'backend': options.backend,
        'jobs': options.jobs,
        'seeds': {
            'experiment_seed': options.settings.seed,
            'trials': {f'exp{e}/{c}/{t}': j.seed
                       for (e, c, t), j in sorted(the_plan.trial_jobs.items())},
            'experts': {f'{k[0]}/{"shared" if k[1] is None else k[1]}': j.seed
                        for k, j in sorted(the_plan.expert_jobs.items(),
                                           key=lambda kv: (kv[0][0], -1 if kv[0][1] is None
                                                          else kv[0][1]))},
        },
        'configuration': options.configuration().manifest(),
        'config_sha256': config_digest(options.configuration()),
        'versions': _versions(),
        'git': _git_commit(),
        'host': {'cpus': os.cpu_count(), 'platform': platform.platform()},
        'jobs_computed': computed,
        'jobs_kept': kept,
        'robot_steps_computed': steps,
        'worker_cpu_seconds': cpu_seconds,
        'robot_steps_per_cpu_second': steps / cpu_seconds if cpu_seconds > 0 else 0.0,
        'compute_seconds': compute_seconds,
        'wall_seconds': seconds,
        'robot_steps_per_second': steps / compute_seconds if compute_seconds > 0 else 0.0,
        'all_jobs': all_jobs_totals(the_plan),
    }


def all_jobs_totals(the_plan: Plan) -> dict[str, float]:
    """Robot-steps, seconds and CPU seconds of every job of the plan, kept or computed now.

    A suite resumed over several invocations computes part of its jobs each time; these totals,
    read from the trial files and experts' meta.json, are what the whole suite cost.
    """
    totals = {'jobs': 0, 'robot_steps': 0, 'job_seconds': 0.0, 'cpu_seconds': 0.0}
    files = [Path(job.path) for job in the_plan.trial_jobs.values()]
    files += [Path(job.directory) / jobs.EXPERT_META for job in the_plan.expert_jobs.values()]
    for path in files:
        data = results.read_json(path)
        if not isinstance(data, dict):
            continue
        totals['jobs'] += 1
        totals['robot_steps'] += int(data.get('robot_steps', 0))
        totals['job_seconds'] += float(data.get('seconds', 0.0))
        totals['cpu_seconds'] += float(data.get('cpu_seconds', 0.0))
    return totals
