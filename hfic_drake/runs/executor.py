"""The Dask executor shared by `hfic sweep`, `hfic compare` and `hfic speed-limit`.

`dask_client(workers, scheduler)` opens a `distributed.Client`: on a `LocalCluster` of
`workers` processes with one thread each (started and closed here), or on an existing
cluster at `scheduler`. A task is a plain function of plain data: it receives the YAML text
of a fully resolved scenario, builds the diagram, and returns numpy arrays or numbers, so no
pydrake object crosses a process boundary. Workers never get a Meshcat.

`submit(client, function, *args)` runs a task in a worker's run process: a child Python
process that the task itself starts on first use and keeps for the next ones, and replaces
once its peak resident memory has grown RUN_PROCESS_BUDGET_MIB past what it held after its
first run. So a worker's memory stays bounded on any cluster, ours or one whose workers we
do not configure (`--scheduler`), whatever a run leaves behind; a run that crashes its
process becomes that run's error, and the worker itself never imports pydrake.
"""

import contextlib
import gc
import importlib
import logging
import os
import pickle
import resource
import signal
import socket
import subprocess
import sys
import threading
import traceback
from multiprocessing.connection import Connection

# A worker's math libraries run single-threaded: the parallelism is one run per worker
# process, and a second level of threads on the shared cores only adds contention. They
# must be in the worker's environment when its process starts, before it imports numpy.
SINGLE_THREADED = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
                   "MKL_NUM_THREADS": "1"}


@contextlib.contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None):
    """A Client on a new LocalCluster of `workers` single-threaded processes (default: the
    number of cores), or on the cluster of `scheduler` (an address such as
    tcp://host:8786); the LocalCluster is closed on exit.

    For a LocalCluster, SINGLE_THREADED is written into this process's environment: the
    nanny passes its own process's values of these variables (over its configuration) to
    the processes it spawns, and writes them into its environment itself before each spawn
    (so this process's numpy, already loaded, keeps its threads)."""
    from distributed import Client, LocalCluster  # (not imported by `hfic --help`)

    if scheduler:
        try:
            client = Client(scheduler, timeout=10)
        except OSError as e:  # distributed's own wording, e.g. "Timed out ... after 10 s"
            raise ConnectionError(f"cannot reach the Dask scheduler at {scheduler}: {e}") \
                from None
        with client:
            yield client
        return
    n = workers or os.cpu_count() or 1
    if n < 1:
        raise ValueError(f"--workers must be at least 1, got {workers}")
    os.environ.update(SINGLE_THREADED)
    # The workers log only what is critical: a run's own errors come back as its result,
    # and a Ctrl-C (sent to the whole process group) would otherwise make each worker print
    # the tracebacks of its closed connections.
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                      dashboard_address=":0", silence_logs=logging.CRITICAL) as cluster, \
            Client(cluster) as client:
        try:
            yield client
        except TasksInterrupted:
            # A run inside Simulator.AdvanceTo cannot be cancelled, and a graceful close
            # waits for it: end the worker processes this command started (and hush
            # distributed's reports of the connections that this closes).
            logging.getLogger("distributed").setLevel(logging.CRITICAL)
            for nanny in cluster.workers.values():
                if nanny.pid is not None:
                    with contextlib.suppress(ProcessLookupError):
                        os.kill(nanny.pid, signal.SIGKILL)
            raise


def total_threads(client) -> int:
    """The number of runs the cluster executes at once."""
    return max(1, sum(client.nthreads().values()))


def simulate_text(scenario_yaml: str):
    """Task: builds and runs the scenario; returns its SimulationResult (numpy logs)."""
    from ..station.simulation import simulate

    from ..scenario.loader import scenario_from_text

    return simulate(scenario_from_text(scenario_yaml, "task scenario", dumped=True),
                    progress=False)


# What a run process may grow past its first run before it is replaced [MiB]. The diagrams
# are freed after each run (builder.Station.release), so the growth is what pydrake or a
# library keeps that we do not know of; the bound holds whatever it is.
RUN_PROCESS_BUDGET_MIB = 150.0


class RunProcessDied(RuntimeError):
    """The run process ended during a run (a crash, or killed)."""


def _peak_rss_mib() -> float:
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB (bytes on macOS)
    return peak / (2.0 ** 20 if sys.platform == "darwin" else 1024.0)


class RunProcess:
    """A child Python process that calls functions by name, one at a time (`serve`)."""

    def __init__(self):
        ours, theirs = socket.socketpair()
        with theirs:
            # The worker's own module path, and its math libraries single-threaded: the
            # parallelism is one run per worker thread.
            env = {**os.environ, **SINGLE_THREADED, "PYTHONPATH": os.pathsep.join(sys.path)}
            self._process = subprocess.Popen(
                [sys.executable, "-c",
                 f"from hfic_drake.runs.executor import serve; serve({theirs.fileno()})"],
                pass_fds=[theirs.fileno()], stdin=subprocess.DEVNULL, env=env)
        self._connection = Connection(ours.detach())
        self.pid = self._process.pid
        self.runs = 0
        self.first_peak_mib = self.peak_mib = None
        self.usable = True  # false once it died or a call did not complete

    def call(self, name: str, args: tuple):
        """`name` ("module:function") called with `args` in the process; its exception is
        raised here (with the process's traceback as a note)."""
        self.usable = False
        try:
            self._connection.send((name, args))
            ok, value, self.peak_mib = self._connection.recv()
        except (EOFError, OSError):
            code = self._process.wait()
            how = f"killed by {signal.Signals(-code).name}" if code < 0 else f"exit code {code}"
            raise RunProcessDied(f"the run process ended during the run ({how})") from None
        self.usable = True
        self.runs += 1
        if self.first_peak_mib is None:
            self.first_peak_mib = self.peak_mib
        if not ok:
            raise value
        return value

    def grown_mib(self) -> float:
        """Its peak resident memory past the peak after its first run [MiB]."""
        return 0.0 if self.first_peak_mib is None else self.peak_mib - self.first_peak_mib

    def close(self) -> None:
        """Ends the process: at the end of its input, or killed if it is in a call."""
        self._connection.close()
        if not self.usable:
            self._process.kill()
        try:
            self._process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self._process.kill()
            self._process.wait()


_idle: list[RunProcess] = []  # this worker's run processes between tasks
_idle_lock = threading.Lock()


def in_run_process(name: str, *args):
    """Task: `name` ("module:function") called with `args` in one of this worker's run
    processes (started when none is idle; replaced past RUN_PROCESS_BUDGET_MIB)."""
    with _idle_lock:
        process = _idle.pop() if _idle else None
    if process is None:
        process = RunProcess()
    try:
        return process.call(name, args)
    finally:
        if process.usable and process.grown_mib() <= RUN_PROCESS_BUDGET_MIB:
            with _idle_lock:
                _idle.append(process)
        else:
            process.close()


def submit(client, function, *args, key: str | None = None):
    """A future of `function(*args)` (a module-level function) run in a worker's run
    process."""
    return client.submit(in_run_process, f"{function.__module__}:{function.__qualname__}",
                         *args, key=key, pure=False)


def submit_each(client, function, items) -> list:
    """`submit(client, function, item)` for each of `items`."""
    return [submit(client, function, item) for item in items]


def serve(fd: int) -> None:
    """A run process's loop on the connection `fd`: calls each (name, args) received and
    sends back (ok, its result or exception, the peak resident memory [MiB]); collects the
    garbage after each call (the released diagrams); ends at the end of its input, or
    within a second of its worker's end."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # (a Ctrl-C reaches the process group)
    connection = Connection(fd)
    parent = os.getppid()

    def orphaned():
        while os.getppid() == parent:
            threading.Event().wait(1.0)
        os._exit(1)

    threading.Thread(target=orphaned, daemon=True).start()
    while True:
        try:
            name, args = connection.recv()
        except (EOFError, OSError):  # the worker closed the connection, or is gone
            return
        module, _, function = name.partition(":")
        try:
            reply = (True, getattr(importlib.import_module(module), function)(*args))
        except Exception as e:  # noqa: BLE001 -- raised again in the worker
            e.add_note("in the run process:\n" + "".join(traceback.format_exception(e)))
            try:
                pickle.loads(pickle.dumps(e))
            except Exception:  # noqa: BLE001 -- e.g. an exception of required arguments
                e = RuntimeError(f"{type(e).__name__}: {e}")
            reply = (False, e)
        gc.collect()
        try:
            connection.send((*reply, _peak_rss_mib()))
        except OSError:  # the worker is gone (a Ctrl-C ended it during the call)
            return


class TasksInterrupted(Exception):
    """SIGINT or SIGTERM arrived while tasks were running."""


@contextlib.contextmanager
def stop_on_signals():
    """Yields an Event set by SIGINT / SIGTERM (instead of a KeyboardInterrupt raised at
    an arbitrary point inside Dask); restores the previous handlers on exit."""
    stop = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield stop  # signals reach only the main thread; the caller may set `stop` itself
        return
    previous = {s: signal.signal(s, lambda *_: stop.set())
                for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stop
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def as_finished(client, futures, stop: threading.Event | None = None, poll: float = 0.2):
    """Yields each future as it finishes: the package's one wait loop. As soon as `stop` is
    set it raises TasksInterrupted; the unfinished futures are cancelled then, and whenever
    the caller stops iterating early."""
    from distributed import wait

    pending = set(futures)
    try:
        while pending:
            if stop is not None and stop.is_set():
                raise TasksInterrupted()
            try:
                finished = wait(pending, timeout=poll, return_when="FIRST_COMPLETED").done
            except TimeoutError:
                continue
            for future in finished:
                pending.discard(future)
                yield future
    finally:
        if pending:
            client.cancel(list(pending))


def gather(client, futures: list, stop: threading.Event | None = None,
           poll: float = 0.2) -> list:
    """The futures' results in order; raises TasksInterrupted (after cancelling them) as
    soon as `stop` is set."""
    for _ in as_finished(client, futures, stop, poll):
        pass
    return client.gather(futures)
