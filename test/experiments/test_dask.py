"""The suite on Dask, against real `dask scheduler` and `dask worker` processes on 127.0.0.1.

Each fault is made to happen for certain, not hoped for: the gated trial (dask_gate.py) tells
the test which worker is in the middle of it, and waits there until the test has done its
worst. Every wait has a timeout; every process the test starts is stopped in `finally`.
"""

from __future__ import annotations

import contextlib
import csv
import os
import signal
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import dask_gate
import pins
import psutil
import pytest
from output_lines import sigint_as_in_a_terminal

from preference_advice_ros.experiments import backends, results
from preference_advice_ros.experiments.settings import Settings, StatsSettings
from preference_advice_ros.experiments.suite import SuiteOptions, run_suite

REPO = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
DASK = str(Path(sys.executable).with_name('dask'))
pytestmark = pytest.mark.slow


class Cluster:
    """A scheduler and its workers, each a process of its own."""

    def __init__(self, folder: Path, env: dict[str, str]) -> None:
        self.folder = folder
        self.env = {**os.environ, **env,
                    'PYTHONPATH': os.pathsep.join([str(HERE), os.environ.get('PYTHONPATH', '')])}
        self.scheduler: subprocess.Popen[bytes] | None = None
        self.workers: list[subprocess.Popen[bytes]] = []
        self.address = ''

    def start(self, workers: int, wait_until) -> None:
        """Start the scheduler on a free port, then `workers` single-threaded workers."""
        file = self.folder / 'scheduler.json'
        file.unlink(missing_ok=True)
        self.scheduler = self._spawn([DASK, 'scheduler', '--host', '127.0.0.1', '--port', '0',
                                      '--no-dashboard', '--scheduler-file', str(file)],
                                     'scheduler')
        data = wait_until(lambda: results.read_json(file), 60, 'the scheduler file')
        self.address = data['address']
        for i in range(workers):
            self.workers.append(self._spawn(
                [DASK, 'worker', self.address, '--nthreads', '1', '--no-nanny',
                 '--no-dashboard', '--name', f'w{i}'], f'worker{i}'))
        from distributed import Client

        with Client(self.address, timeout=30, set_as_default=False) as client:
            client.wait_for_workers(workers, timeout=120)

    def _spawn(self, argv: list[str], name: str) -> subprocess.Popen[bytes]:
        log = open(self.folder / f'{name}.log', 'ab')  # noqa: SIM115 (closed with the process)
        return subprocess.Popen(argv, env=self.env, cwd=REPO, stdout=log, stderr=log,
                                start_new_session=True)

    def stop(self) -> None:
        """Kill whatever is left, and reap it."""
        for process in [*self.workers, *([self.scheduler] if self.scheduler else [])]:
            if process.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(process.pid, signal.SIGKILL)
            process.wait(timeout=30)


@contextlib.contextmanager
def dask_cluster(folder: Path, workers: int, wait_until, **env: str) -> Iterator[Cluster]:
    """A running cluster for the block; every process is gone afterwards."""
    cluster = Cluster(folder, env)
    try:
        cluster.start(workers, wait_until)
        yield cluster
    finally:
        cluster.stop()


def _options(out: Path, backend: str, jobs: int, experiments: tuple[int, ...],
             scheduler: str | None = None) -> SuiteOptions:
    return SuiteOptions(Settings(**pins.TINY), experiments, out, jobs, backend,
                        StatsSettings(), progress=False, scheduler=scheduler)


def _rows(path: Path) -> list[tuple[str, ...]]:
    with open(path, newline='') as handle:
        return [tuple(row) for row in csv.reader(handle)][1:]


def test_a_worker_killed_mid_job_has_the_job_rerun_elsewhere_with_identical_results(
        tmp_path, wait_until):
    backends.register_backend('gated', dask_gate.PATH)
    experiments = (1, 3)  # peers, and novices with experts (checkpoints travel as bytes)
    reference = tmp_path / 'reference'
    run_suite(_options(reference, 'embedded', 1, experiments), on_message=lambda text: None)
    gate = tmp_path / 'gate'
    gate.mkdir()
    out = tmp_path / 'out'
    outcome: dict[str, object] = {}

    def client() -> None:
        try:
            outcome['result'] = run_suite(_options(out, 'gated', 2, experiments, address),
                                          on_message=lambda text: None)
        except BaseException as error:  # reported by the assertion below
            outcome['error'] = error

    with dask_cluster(tmp_path, 2, wait_until, GATE_DIR=str(gate)) as cluster:
        address = cluster.address
        thread = threading.Thread(target=client, daemon=True)
        thread.start()
        started = wait_until(lambda: list(gate.glob('started.*')), 180,
                             'the gated trial to start on a worker')
        victim = int(started[0].suffix[1:])
        assert victim in [w.pid for w in cluster.workers]
        os.kill(victim, signal.SIGKILL)  # in the middle of the gated trial
        wait_until(lambda: cluster.workers[[w.pid for w in cluster.workers].index(victim)]
                   .poll() is not None, 30, 'the killed worker to be gone')
        (gate / 'release').write_text('')
        thread.join(timeout=600)
        assert not thread.is_alive(), 'the suite hangs after a worker was killed'
    assert 'error' not in outcome, outcome.get('error')
    reruns = {p.name for p in gate.glob('started.*')}
    assert len(reruns) == 2 and f'started.{victim}' in reruns  # it ran again, elsewhere
    for number in experiments:
        rows = _rows(out / f'exp{number}' / 'runs.csv')
        keys = [row[:3] for row in rows]
        assert len(keys) == len(set(keys))  # nothing duplicated
        assert (out / f'exp{number}' / 'runs.csv').read_bytes() == \
            (reference / f'exp{number}' / 'runs.csv').read_bytes()


CLIENT = ("import sys; from preference_advice_ros.experiments import backends, cli; "
          f"backends.register_backend('gated', {dask_gate.PATH!r}); "
          "sys.exit(cli.main(sys.argv[1:]))")
QUICK = ['--quick', '--exp', '1', '--trials', '2', '--runs', '3']


def test_the_scheduler_gone_stops_the_client_clearly_keeping_finished_jobs(tmp_path,
                                                                           wait_until):
    gate = tmp_path / 'gate'
    gate.mkdir()
    out = tmp_path / 'out'
    env = {**os.environ, 'GATE_DIR': str(gate),
           'PYTHONPATH': os.pathsep.join([str(HERE), os.environ.get('PYTHONPATH', '')])}
    with dask_cluster(tmp_path, 2, wait_until, GATE_DIR=str(gate)) as cluster:
        client = subprocess.Popen(
            [sys.executable, '-c', CLIENT, *QUICK, '--backend', 'gated',
             '--jobs', '1', '--scheduler', cluster.address, '--out', str(out)],
            cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            start_new_session=True)
        try:
            # The gated trial holds one worker, the other finishes trials: when the scheduler
            # goes, some jobs are finished and one certainly is not.
            def running(found: object) -> object:
                if client.poll() is not None:
                    raise AssertionError(f'the client ended early: {client.communicate()}')
                return found

            wait_until(lambda: running(list(gate.glob('started.*'))), 180, 'the gated trial')
            wait_until(lambda: running(list(out.glob('exp1/trials/*/*.json'))), 180,
                       'a finished trial')
            assert cluster.scheduler is not None
            os.killpg(cluster.scheduler.pid, signal.SIGKILL)
            _, stderr = client.communicate(timeout=180)
        finally:
            if client.poll() is None:
                os.killpg(client.pid, signal.SIGKILL)
                client.wait(timeout=30)
    assert client.returncode == 1, stderr
    assert 'Traceback' not in stderr
    assert 'lost the Dask scheduler' in stderr and 'rerun the same command' in stderr
    kept = {p: p.read_bytes() for p in out.glob('exp1/trials/*/*.json')}
    assert 1 <= len(kept) < 6  # the gated trial never finished
    (gate / 'release').write_text('')
    again = subprocess.run([sys.executable, '-c', CLIENT, *QUICK, '--backend',
                            'gated', '--jobs', '1', '--out', str(out)], cwd=REPO, env=env,
                           capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert f'{len(kept)} job(s) already complete' in again.stderr
    for path, content in kept.items():
        assert path.read_bytes() == content
    assert len(list(out.glob('exp1/trials/*/*.json'))) == 6


def test_sigterm_stops_like_ctrl_c_with_exit_143_and_no_worker_left(tmp_path, wait_until):
    out = tmp_path / 'quick'
    process = subprocess.Popen(
        [sys.executable, '-m', 'preference_advice_ros.cli', 'experiments', '--quick', '--exp',
         '1', '--trials', '15', '--jobs', '2', '--out', str(out)],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True, preexec_fn=sigint_as_in_a_terminal)
    children: list[psutil.Process] = []
    try:
        wait_until(lambda: list(out.glob('exp1/trials/*/*.json')), 180, 'a completed trial')
        children = psutil.Process(process.pid).children(recursive=True)
        assert children  # the local cluster's workers
        process.send_signal(signal.SIGTERM)  # what `timeout`, systemd and docker send
        _, stderr = process.communicate(timeout=120)
        wait_until(lambda: not [c for c in children if c.is_running()
                                and c.status() != psutil.STATUS_ZOMBIE], 60,
                   'every worker process to end')
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait(timeout=30)
        for child in children:
            with contextlib.suppress(psutil.Error):
                child.kill()
    assert process.returncode == 143, stderr
    assert 'Traceback' not in stderr
    assert 'terminated' in stderr and 'Rerun the same command' in stderr
    assert 1 <= len(list(out.glob('exp1/trials/*/*.json'))) < 45


def test_a_sweep_on_a_real_cluster_writes_the_same_files_as_in_one_process(tmp_path,
                                                                           wait_until):
    from test_sweep import run_small_sweep

    local = run_small_sweep(tmp_path / 'local')
    with dask_cluster(tmp_path, 2, wait_until) as cluster:
        remote = run_small_sweep(tmp_path / 'cluster', cluster.address, jobs=2)
    tables = [p.relative_to(tmp_path / 'local') for p in local if p.suffix == '.csv']
    assert [p.relative_to(tmp_path / 'cluster') for p in remote if p.suffix == '.csv'] == tables
    assert any(p.name == 'sweep.csv' for p in tables)
    for path in tables:
        assert (tmp_path / 'cluster' / path).read_bytes() == \
            (tmp_path / 'local' / path).read_bytes(), path


def test_the_local_cluster_runs_without_dasks_profiler_and_stealing_nor_port_8787():
    import socket
    import warnings

    import dask
    import distributed  # noqa: F401 - loads Dask's distributed config defaults

    from preference_advice_ros.experiments import executor

    def settings() -> tuple:
        return tuple(dask.config.get(k) for k in executor.LOCAL_CLUSTER_CONFIG)

    before = settings()
    with contextlib.ExitStack() as stack:
        taken = stack.enter_context(socket.socket())
        with contextlib.suppress(OSError):  # Dask's default HTTP port, taken as by another run
            taken.bind(('127.0.0.1', 8787))
            taken.listen()
        caught = stack.enter_context(warnings.catch_warnings(record=True))
        warnings.simplefilter('always')
        client = stack.enter_context(executor.connect(1, None))
        assert not [w for w in caught if '8787' in str(w.message)]
        (worker,) = client.run(settings).values()
        assert worker == tuple(executor.LOCAL_CLUSTER_CONFIG.values())
        assert client.run_on_scheduler(settings) == worker
    assert settings() == before  # this process's own config is restored
