"""The Dask executor shared by `hfic sweep`, `hfic compare` and `hfic speed-limit`.

`dask_client(workers, scheduler)` opens a `distributed.Client`: on a `LocalCluster` of
`workers` processes with one thread each (started and closed here), or on an existing
cluster at `scheduler`. A task is a plain function of plain data: it receives the YAML text
of a fully resolved scenario, builds the diagram inside the worker, and returns numpy arrays
or numbers, so no pydrake object crosses a process boundary. Workers never get a Meshcat.
"""

import contextlib
import logging
import os
import signal
import threading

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


def gather(client, futures: list, stop: threading.Event | None = None,
           poll: float = 0.2) -> list:
    """The futures' results in order; raises TasksInterrupted (after cancelling them) as
    soon as `stop` is set."""
    from distributed import wait

    pending = set(futures)
    while pending:
        if stop is not None and stop.is_set():
            client.cancel(futures)
            raise TasksInterrupted()
        try:
            pending = wait(pending, timeout=poll, return_when="FIRST_COMPLETED").not_done
        except TimeoutError:
            pass
    return client.gather(futures)
