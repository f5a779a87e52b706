"""Where the suite's jobs run: in this process, or on Dask (a LocalCluster or a running cluster).

`run_jobs` is the one entry point. Jobs run in this process when a caller's backend object
serves them (`SuiteOptions.factory`: the ROS coordinator) or when one worker is asked for and
no scheduler is named; otherwise they are submitted to Dask's distributed scheduler: by
default a LocalCluster of `jobs` single-threaded worker processes, with `scheduler` a running
`dask scheduler` and its `dask worker`s on any hosts. Either way a job's outcome (its result
bytes) travels back here and `jobs.store` writes it atomically, so workers need no shared
filesystem, and a job that ran twice (its worker died after finishing) is written once.

Faults: a worker killed mid-job has its job rerun on another worker by the scheduler (Dask
gives up on a job after `distributed.scheduler.allowed-failures` deaths, reported as a failed
job); a scheduler that goes away stops the run with `SchedulerLost` (finished jobs are already
on disk, a rerun continues); Ctrl-C and SIGTERM raise `SuiteInterrupted` after the cluster is
closed, so no worker process outlives the suite.
"""

from __future__ import annotations

import contextlib
import logging
import queue
import signal
import threading
import uuid
import zlib
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from preference_advice_ros.experiments import jobs
from preference_advice_ros.experiments.options import SuiteInterrupted, Terminated
from preference_advice_ros.experiments.protocols import BackendFactory, BackendStopped

Job = jobs.ExpertJob | jobs.TrialJob
#: Receives a finished job and its outcome (the client stores it).
OnDone = Callable[[Job, dict[str, Any]], None]
#: Receives (job id, run, runs, iterations, robot-steps) of every finished run.
OnRun = Callable[[int, int, int, int, int], None]

#: How long to wait for a named scheduler to answer before giving up.
CONNECT_TIMEOUT = 10.0
#: How long closing the cluster may take before its worker processes are killed.
CLOSE_TIMEOUT = 20.0


class SchedulerError(ValueError):
    """The named Dask scheduler cannot be reached (a usage error: exit 2)."""


class SchedulerLost(RuntimeError):
    """The Dask scheduler went away mid-run; finished jobs are kept."""

    def __init__(self, address: str, done: int, total: int) -> None:
        """Record where it was and how far the run got."""
        super().__init__(f'lost the Dask scheduler at {address} after {done} of {total} jobs')
        self.done = done
        self.total = total


#: Dask settings of the local cluster (see `connect`); `dask worker`s started by hand on
#: other hosts take the same as environment variables (README, "Running on several machines").
LOCAL_CLUSTER_CONFIG = {
    'distributed.worker.profile.enabled': False,
    'distributed.admin.system-monitor.interval': '5s',
    'distributed.scheduler.work-stealing': False,
}


def priority(job: Job) -> tuple[int, int, int]:
    """Experts first (trials wait for them), then the longest trials first."""
    if isinstance(job, jobs.ExpertJob):
        return (0, 0, job.ident)
    return (1, -job.cost(), job.ident)


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Within the block, SIGTERM raises `Terminated` (a KeyboardInterrupt) like Ctrl-C."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise Terminated(signum)

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def run_jobs(todo: Sequence[Job], needs: dict[int, set[int]], n_jobs: int,
             on_run: OnRun, on_done: OnDone, factory: BackendFactory | None = None,
             scheduler: str | None = None) -> None:
    """Run `todo` (a job after the jobs it `needs`), handing each outcome to `on_done`.

    Raises:
        SuiteInterrupted: On Ctrl-C or SIGTERM, after every worker has stopped.
        SchedulerError: If `scheduler` cannot be reached.
        SchedulerLost: If the scheduler goes away mid-run.
        jobs.JobError: Naming the first job that failed.
    """
    with sigterm_as_interrupt():
        if factory is not None or (scheduler is None and (n_jobs <= 1 or len(todo) <= 1)):
            _run_here(todo, on_run, on_done, factory)
        else:
            _run_on_dask(todo, needs, n_jobs, on_run, on_done, scheduler)


def _run_here(todo: Sequence[Job], on_run: OnRun, on_done: OnDone,
              factory: BackendFactory | None) -> None:
    done = 0
    try:
        for job in sorted(todo, key=priority):
            on_done(job, jobs.compute(job, on_run, factory))
            done += 1
    except Terminated as stop:
        raise SuiteInterrupted(done, len(todo), stop.signum) from None
    except (KeyboardInterrupt, BackendStopped):
        raise SuiteInterrupted(done, len(todo)) from None


# --- Dask -------------------------------------------------------------------------------------


def dask_setup(worker: Any) -> None:
    """Worker preload: Ctrl-C reaches the whole process group; only the client handles it."""
    with contextlib.suppress(ValueError):  # not the main thread: nothing to do
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _blob(data: bytes) -> bytes:
    """An expert checkpoint's (compressed) bytes, as a task the cluster can recompute."""
    return data


def _remote(job: Job, blobs: Sequence[bytes] | None, topic: str) -> dict[str, Any]:
    """Run one job on a Dask worker; per-run progress goes to the client as events.

    Checkpoints travel compressed both ways: a Q-table checkpoint is mostly zeros (12.5 MB
    -> 57 kB with zlib level 1 at the tiny preset).
    """
    from distributed import get_worker

    worker = get_worker()

    def progress(ident: int, run: int, runs: int, iterations: int, steps: int) -> None:
        worker.log_event(topic, (ident, run, runs, iterations, steps))

    plain = None if blobs is None else [zlib.decompress(b) for b in blobs]
    outcome = jobs.compute(job, progress, None, plain)
    if 'snapshots' in outcome:
        outcome['snapshots'] = {k: zlib.compress(v, 1) for k, v in outcome['snapshots'].items()}
    return outcome


@contextlib.contextmanager
def connect(n_jobs: int, scheduler: str | None) -> Iterator[Any]:
    """A Dask client: on a new LocalCluster of `n_jobs` workers, or on `scheduler`."""
    import dask
    from distributed import Client, LocalCluster

    # The suite says what matters in one line; Dask's own warnings about workers it
    # restarts or connections it closes are for Dask's developers. Above CRITICAL: after a
    # Ctrl-C the scheduler logs a closed client comm as critical, with a traceback.
    names = [n for n in logging.root.manager.loggerDict
             if n.split('.')[0] in ('distributed', 'tornado')]
    for name in ('distributed', 'tornado', *names):  # Dask's config sets some levels itself
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)
    held = _HeldSignals()
    with contextlib.ExitStack() as stack:
        stack.push(held.release)  # runs last
        cluster = None
        if scheduler is None:
            # Jobs are minutes of pure Python: Dask's sampling profiler (every 10 ms in each
            # worker), its system monitor (every 0.5 s) and work stealing only take CPU from
            # them on a small machine. Workers inherit this from their nanny's config.
            stack.enter_context(dask.config.set(LOCAL_CLUSTER_CONFIG))
            cluster = LocalCluster(n_workers=n_jobs, threads_per_worker=1, processes=True,
                                   dashboard_address=None, memory_limit=0,
                                   # The scheduler's HTTP routes (/health) start even
                                   # without a dashboard: on a free port, not 8787, so two
                                   # suites on one host do not collide (and warn).
                                   scheduler_kwargs={'dashboard_address': '127.0.0.1:0'},
                                   silence_logs=logging.CRITICAL,
                                   preload=['preference_advice_ros.experiments.executor'])
            stack.callback(_quietly, cluster.close, timeout=CLOSE_TIMEOUT)
            client = Client(cluster, set_as_default=False)
        else:
            try:
                client = Client(scheduler, timeout=CONNECT_TIMEOUT, set_as_default=False)
            except (OSError, TimeoutError, ValueError) as error:
                raise SchedulerError(f'cannot reach the Dask scheduler at {scheduler} '
                                     f'({type(error).__name__}: {error})') from None
        stack.callback(_quietly, client.close, timeout=CLOSE_TIMEOUT)  # before the cluster
        stack.push(held.hold)  # runs first: the closes above run whole
        yield client


class _HeldSignals:
    """Exit callbacks: from `hold` to `release`, SIGINT and SIGTERM are only recorded.

    A second Ctrl-C (people press it twice) landing in `LocalCluster.close` broke the close
    half-way, and Dask's exit hook then closed the cluster again with a 10 s timeout. So the
    client and the cluster close whole; the handlers are put back afterwards, and a signal
    that interrupted nothing (the block was ending normally) is raised then.
    """

    def __init__(self) -> None:
        self.previous: dict[int, Any] = {}
        self.received: list[int] = []

    def hold(self, kind: type | None, error: BaseException | None, trace: Any) -> bool:
        """From now on only record SIGINT and SIGTERM (in the main thread: others cannot)."""
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self.previous[sig] = signal.signal(sig, self._record)
        return False

    def _record(self, signum: int, frame: Any) -> None:
        self.received.append(signum)

    def release(self, kind: type | None, error: BaseException | None, trace: Any) -> bool:
        """Put the handlers back; raise a recorded signal if nothing else stopped the block."""
        for sig, handler in self.previous.items():
            signal.signal(sig, handler)
        self.previous.clear()
        if self.received and kind is None:
            if self.received[0] == signal.SIGTERM:
                raise Terminated(signal.SIGTERM)
            raise KeyboardInterrupt
        return False


def _quietly(close: Callable[..., Any], **kwargs: Any) -> None:
    with contextlib.suppress(Exception):
        close(**kwargs)


def check_scheduler(address: str) -> None:
    """Connect to `address` once and go (bad input is refused before any work).

    Raises:
        SchedulerError: If it cannot be reached.
    """
    with connect(1, address):
        pass


def _run_on_dask(todo: Sequence[Job], needs: dict[int, set[int]], n_jobs: int,
                 on_run: OnRun, on_done: OnDone, scheduler: str | None) -> None:
    total = len(todo)
    done: set[int] = set()
    address = scheduler or 'the local cluster'
    try:
        with connect(min(n_jobs, total), scheduler) as client:
            _drive(client, todo, needs, on_run, on_done, done, address)
    except Terminated as stop:
        raise SuiteInterrupted(len(done), total, stop.signum) from None
    except KeyboardInterrupt:
        raise SuiteInterrupted(len(done), total) from None


def _drive(client: Any, todo: Sequence[Job], needs: dict[int, set[int]], on_run: OnRun,
           on_done: OnDone, done: set[int], address: str) -> None:
    from distributed import CancelledError

    events: queue.Queue[tuple[str, Any]] = queue.Queue()
    topic = f'preference-advice-{uuid.uuid4().hex}'
    client.subscribe_topic(topic, lambda event: events.put(('run', event[1])))
    waiting = sorted(todo, key=priority)
    rank = {job.ident: i for i, job in enumerate(waiting)}
    by_ident = {job.ident: job for job in todo}
    running: dict[int, Any] = {}
    blobs: dict[str, Any] = {}  # an expert checkpoint's path -> its bytes, on the cluster
    packed: dict[str, bytes] = {}  # checkpoints trained now, as they arrived (compressed)

    def submit_ready() -> None:
        for job in list(waiting):
            if needs.get(job.ident, set()) <= done:
                waiting.remove(job)
                args: list[Any] = [job, None, topic]
                if isinstance(job, jobs.TrialJob) and job.experts:
                    for ref in job.experts:
                        if ref.path not in blobs:
                            # A task, not `scatter`: should the worker holding it die, the
                            # scheduler recomputes it from the graph (scattered data is lost).
                            data = packed.pop(ref.path, None)
                            if data is None:
                                with open(ref.path, 'rb') as handle:
                                    data = zlib.compress(handle.read(), 1)
                            blobs[ref.path] = client.submit(
                                _blob, data, key=f'checkpoint-{uuid.uuid4().hex}',
                                priority=len(rank), pure=False)
                    args[1] = [blobs[ref.path] for ref in job.experts]
                # Dask's priorities: higher first; the key names the job in Dask's tools.
                future = client.submit(_remote, *args, key=f'{job.label()}-{uuid.uuid4().hex}',
                                       priority=len(rank) - rank[job.ident], pure=False)
                future.add_done_callback(lambda f, ident=job.ident: events.put(('done', ident)))
                running[job.ident] = future

    submit_ready()
    while running:
        try:
            kind, message = events.get(timeout=0.5)
        except queue.Empty:
            if client.status not in ('running', 'newly-created'):
                raise SchedulerLost(address, len(done), len(todo)) from None
            continue
        if kind == 'run':
            on_run(*message)
            continue
        future = running.pop(message)
        try:
            outcome = future.result()
        except CancelledError:
            raise SchedulerLost(address, len(done), len(todo)) from None
        except jobs.JobError:
            raise
        except Exception as error:  # KilledWorker, a lost connection...
            name = by_ident[message].label()
            if type(error).__name__ == 'KilledWorker':
                raise jobs.JobError(f'{name} failed: it ended its worker process every time '
                                    f'it was tried ({error})') from error
            if client.status not in ('running', 'newly-created'):
                raise SchedulerLost(address, len(done), len(todo)) from None
            raise jobs.JobError(f'{name} failed: {type(error).__name__}: {error}') from error
        job = by_ident[message]
        if isinstance(job, jobs.ExpertJob):
            for runs, data in outcome['snapshots'].items():
                packed[str(jobs.snapshot_path(job.directory, runs))] = data
            outcome['snapshots'] = {k: zlib.decompress(v)
                                    for k, v in outcome['snapshots'].items()}
        # The last runs' progress events may still be on their way: they only move the bar.
        on_done(job, outcome)
        done.add(message)
        submit_ready()
    if waiting:
        raise RuntimeError('jobs wait for experts that are not planned')
    with contextlib.suppress(Exception):
        client.unsubscribe_topic(topic)
