"""Where batches of independent tasks run: this process, a pool of local
worker processes, or Dask distributed.

This is the package's one executor of batches (evaluation runs, dataset
recognition, sweeps).  Two other places start processes without it, by
design: :mod:`agr_plan.procs` runs one external program (Fast Downward) per
call inside a task and only guarantees that its process group dies with the
call; the anytime search's helpers (:mod:`agr_plan.contingent.parallel`) are
forked once for a whole search, share its memory and exchange bounds with it
while they run, which is not a batch of independent tasks (that module's
docstring says why in full).

A batch is ``fn(shared, task)`` for every task of a list; :meth:`Engine.map`
yields ``(index, result)`` pairs as tasks finish (completion order: callers
that need a fixed order sort by index).  ``fn`` must be a module-level
function, ``shared`` is handed to every call once per worker, tasks and
results are pickled.  No backend decides anything a result depends on --
every task carries its own seed -- so results are identical for any worker
count and any scheduler.

Schedulers (``--scheduler``):

* ``local`` (the default) -- this machine: a Dask ``LocalCluster`` of
  ``workers`` single-threaded worker processes when Dask is installed
  (``pip install 'agr-plan[distributed]'``), else the process pool;
* ``processes`` -- the process pool, always;
* ``tcp://HOST:PORT`` -- the Dask scheduler of a cluster started with
  ``dask scheduler`` and ``dask worker`` (the workers must be able to import
  the same agr_plan).

With one worker, or one task, the batch runs in this process.

The process pool is our own rather than ``multiprocessing.Pool``: a
terminal's Ctrl-C goes to the whole foreground process group, which made
``Pool`` workers print tracebacks, and ``Pool.terminate`` can deadlock on a
worker killed while holding its task queue's lock.  Here each worker is
forked with SIGINT ignored (only the parent acts on Ctrl-C), turns SIGTERM
into an exception (so the ``finally`` blocks that kill its Fast Downward
process groups run, :mod:`agr_plan.procs`), talks to the parent over a pipe
of its own and exits when the pipe closes (the parent is gone).  ``shared``
is inherited through ``fork`` (never pickled).

Shutdown: when the caller leaves :meth:`Engine.map` early or by an
exception -- KeyboardInterrupt and SIGTERM included -- the workers are
stopped first: pool workers get SIGTERM, then SIGKILL after a grace period;
Dask futures are cancelled, and a LocalCluster (whose worker processes are
started with SIGINT ignored) is closed.  Dask workers kill the program groups their
tasks started when they shut down (a worker plugin).
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import multiprocessing.connection
import os
import signal
import threading
import time
import uuid
import warnings
from typing import Any, Callable, Iterator, Sequence

import agr_plan.procs as procs
from agr_plan.errors import AgrError, OptionError

EXTRA = "pip install 'agr-plan[distributed]' (from a checkout: pip install -e '.[distributed]')"
SCHEDULERS = ("local", "processes")
STOP_GRACE = 5.0  # seconds a pool worker gets to stop after SIGTERM


class EngineError(AgrError):
    """A worker process died or a cluster failed (not a bug of the task)."""

    exit_code = 1


def default_workers() -> int:
    return min(8, os.cpu_count() or 1)


def check_scheduler(scheduler: str) -> None:
    """Refuse an unknown scheduler, and a Dask address without Dask."""
    if scheduler in SCHEDULERS:
        return
    if not scheduler.startswith("tcp://") or len(scheduler) <= len("tcp://"):
        raise OptionError(f"must be local, processes or tcp://HOST:PORT, got {scheduler!r}", parameter="scheduler")
    if not have_dask():
        raise OptionError(f"{scheduler} needs Dask distributed, which is not installed: {EXTRA}",
                          parameter="scheduler")


def have_dask() -> bool:
    """Whether Dask distributed is installed (without importing it: see
    :meth:`DaskEngine._connect`)."""
    import importlib.util
    return importlib.util.find_spec("distributed") is not None


class Engine:
    """The base: runs every batch in this process."""

    name = "serial"

    def __init__(self, workers: int = 1) -> None:
        self.workers = workers

    def map(self, fn: Callable[[Any, Any], Any], shared: Any, tasks: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        for i, t in enumerate(tasks):
            yield i, fn(shared, t)

    def close(self) -> None:
        pass

    def __enter__(self) -> "Engine":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def make_engine(scheduler: str = "local", workers: int | None = None) -> Engine:
    """The engine for ``--scheduler`` and ``--workers`` (module docstring);
    nothing is started until a batch needs it."""
    check_scheduler(scheduler)
    if workers is not None and workers < 1:
        raise OptionError(f"must be positive, got {workers}", parameter="workers")
    n = workers if workers is not None else default_workers()
    if scheduler.startswith("tcp://"):
        return DaskEngine(n, scheduler)
    if n == 1:
        return Engine(1)
    if scheduler == "local" and have_dask():
        return DaskEngine(n, None)
    return ProcessEngine(n)


# --------------------------------------------------------------------------- the process pool

def _worker_main(conn, fn: Callable[[Any, Any], Any], shared: Any) -> None:
    """A pool worker: run tasks from ``conn`` until told to stop or the
    parent is gone; quiet on SIGTERM (module docstring)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    try:
        with procs.sigterm_raises():
            while True:
                msg = conn.recv()
                if msg is None:
                    return
                i, task = msg
                try:
                    result = fn(shared, task)
                except Exception as e:  # the task's error, reported by the parent
                    conn.send((i, False, _portable(e)))
                else:
                    conn.send((i, True, result))
    except (KeyboardInterrupt, EOFError, OSError):
        pass  # SIGTERM (procs.Terminated), or the parent went away
    finally:
        procs.shutdown()


def _portable(e: Exception) -> Exception:
    """``e`` if it survives pickling, else an EngineError with its text."""
    import pickle
    try:
        pickle.loads(pickle.dumps(e))
        return e
    except Exception:
        return EngineError(f"{type(e).__name__}: {e}")


class ProcessEngine(Engine):
    """Forked worker processes of our own (module docstring)."""

    name = "processes"

    def __init__(self, workers: int) -> None:
        super().__init__(workers)
        self._live: list[multiprocessing.Process] = []

    def map(self, fn, shared, tasks):
        tasks = list(tasks)
        n = min(self.workers, len(tasks))
        if n <= 1 or "fork" not in multiprocessing.get_all_start_methods():
            yield from Engine.map(self, fn, shared, tasks)
            return
        ctx = multiprocessing.get_context("fork")
        conns = []
        try:
            for _ in range(n):
                parent, child = ctx.Pipe()
                p = ctx.Process(target=_worker_main, args=(child, fn, shared), daemon=True)
                # forked with SIGINT blocked: the child ignores it before unblocking, the
                # parent gets a Ctrl-C of this moment as soon as it unblocks
                signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
                try:
                    p.start()
                finally:
                    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
                child.close()
                self._live.append(p)
                conns.append((p, parent))
            pending = iter(enumerate(tasks))
            busy: dict[Any, Any] = {}  # connection -> its process
            for p, c in conns:
                nxt = next(pending, None)
                c.send(nxt)  # None: stop
                if nxt is not None:
                    busy[c] = p
            while busy:
                ready = multiprocessing.connection.wait(list(busy) + [busy[c].sentinel for c in busy])
                sentinels = {busy[c].sentinel: c for c in busy}
                for r in ready:
                    c = sentinels.get(r, r)  # a dead worker's sentinel stands for its connection
                    if c not in busy:
                        continue
                    try:
                        i, ok, result = c.recv()  # a result sent before dying is still read
                    except EOFError:
                        busy[c].join(STOP_GRACE)
                        raise EngineError(f"a worker process died (exit code {busy[c].exitcode}) while running "
                                          "a task") from None
                    if not ok:
                        raise result
                    nxt = next(pending, None)
                    try:
                        c.send(nxt)  # None: stop
                    except OSError:
                        busy[c].join(STOP_GRACE)
                        raise EngineError(f"a worker process died (exit code {busy[c].exitcode})") from None
                    if nxt is None:
                        del busy[c]
                    yield i, result
        finally:
            self._stop([p for p, _ in conns])
            for _, c in conns:
                c.close()

    def _stop(self, processes: list[multiprocessing.Process]) -> None:
        for p in processes:
            if p.is_alive():
                p.terminate()
        for p in processes:
            p.join(STOP_GRACE)
            if p.is_alive():
                p.kill()
                p.join()
            if p in self._live:
                self._live.remove(p)

    def close(self) -> None:
        self._stop(list(self._live))


# --------------------------------------------------------------------------- Dask

def _dask_call(fn, shared, task, index):
    return index, fn(shared, task)


#: imported by every worker of a new cluster, as part of its start-up rather
#: than of the first task (forked pool workers inherit them already imported)
WARM_MODULES = ("agr_plan.application.evaluate", "agr_plan.recognize.methods")


def _warm() -> None:
    import importlib
    for name in WARM_MODULES:
        with contextlib.suppress(ImportError):
            importlib.import_module(name)


def _kill_children_plugin():
    from distributed.diagnostics.plugin import WorkerPlugin

    class KillChildren(WorkerPlugin):
        """Kill the program groups this worker's tasks started when the
        worker shuts down or is sent SIGTERM (its tasks run in threads, which
        a signal does not interrupt)."""

        def setup(self, worker) -> None:
            if threading.current_thread() is not threading.main_thread():
                return
            old = signal.getsignal(signal.SIGTERM)

            def on_term(signum, frame) -> None:
                procs.shutdown()
                if callable(old):
                    old(signum, frame)
                else:
                    signal.signal(signal.SIGTERM, signal.SIG_DFL)
                    os.kill(os.getpid(), signal.SIGTERM)

            signal.signal(signal.SIGTERM, on_term)

        def teardown(self, worker) -> None:
            procs.shutdown()

    return KillChildren()


def _spawn_ignoring_sigint(cluster, n: int, timeout: float = 60.0) -> None:
    """Start ``n`` workers of a LocalCluster with SIGINT ignored in their
    processes: a disposition of SIG_IGN survives fork and exec, and Python
    keeps an ignored SIGINT, so the terminal's Ctrl-C reaches only this
    process, which closes the cluster.  SIGINT is ignored here only until
    the worker processes exist (tens of milliseconds)."""
    import psutil

    me = psutil.Process()
    before = {c.pid for c in me.children()}

    def spawned() -> int:
        count = 0
        for c in me.children():
            if c.pid in before:
                continue
            try:
                count += "spawn_main" in " ".join(c.cmdline())
            except psutil.Error:
                pass
        return count

    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        cluster.scale(n)
        deadline = time.monotonic() + timeout
        while spawned() < n and time.monotonic() < deadline:
            time.sleep(0.005)
    finally:
        signal.signal(signal.SIGINT, old)


class DaskEngine(Engine):
    """Dask distributed: a LocalCluster (``address`` None) or the scheduler
    at ``address``."""

    name = "dask"

    def __init__(self, workers: int, address: str | None) -> None:
        super().__init__(workers)
        self.address = address
        self._client = None
        self._cluster = None

    @property
    def client(self):
        if self._client is None:
            self._client = self._connect()
        return self._client

    def _connect(self):
        with _signals_deferred():
            from distributed import Client, LocalCluster
            quiet = logging.CRITICAL + 1  # not even its CRITICAL "comm closed" reports while shutting down
            for name in ("distributed", "tornado", "asyncio"):
                logging.getLogger(name).setLevel(quiet)
            if self.address is not None:
                try:
                    client = Client(self.address, timeout=10, set_as_default=False)
                except (OSError, TimeoutError) as e:
                    raise OptionError(f"{self.address}: cannot reach the Dask scheduler ({e})",
                                  parameter="scheduler") from None
            else:
                try:
                    with warnings.catch_warnings():  # "port in use": its HTTP server takes another
                        warnings.simplefilter("ignore")
                        # no dashboard; the scheduler's small HTTP server on a free port
                        self._cluster = LocalCluster(n_workers=0, threads_per_worker=1, processes=True,
                                                     dashboard_address=":0", host="127.0.0.1",
                                                     scheduler_kwargs={"dashboard": False}, silence_logs=quiet)
                    _spawn_ignoring_sigint(self._cluster, self.workers)
                    client = Client(self._cluster, set_as_default=False)
                    client.wait_for_workers(self.workers, timeout=120)
                except Exception as e:
                    self._client = None
                    self.close()
                    raise EngineError(f"cannot start a local Dask cluster: {type(e).__name__}: {e}") from None
            client.register_plugin(_kill_children_plugin(), name="agr-plan-kill-children")
            with contextlib.suppress(Exception):
                client.run(_warm)
        return client

    def map(self, fn, shared, tasks):
        tasks = list(tasks)
        if not tasks:
            return
        if self.address is None and (self.workers <= 1 or len(tasks) == 1):
            yield from Engine.map(self, fn, shared, tasks)
            return
        from distributed import as_completed
        try:
            client = self.client
        except BaseException:
            self.close()
            raise
        token = uuid.uuid4().hex
        with _signals_deferred():
            [shared_f] = client.scatter([shared], broadcast=True, hash=False)
            futures = [client.submit(_dask_call, fn, shared_f, t, i, key=f"agr-plan-{token}-{i}", pure=False)
                       for i, t in enumerate(tasks)]
            waiting = as_completed(futures, loop=client.loop)
        left = len(futures)
        try:
            while left:
                with _signals_deferred():
                    batch = waiting.next_batch(block=False)
                    results = [f.result() for f in batch]  # a task's error is raised here, as it was raised
                if not batch:
                    time.sleep(0.01)  # waits outside distributed's calls: a Ctrl-C here is ours at once
                left -= len(batch)
                yield from sorted(results)
        finally:
            with _signals_deferred(), contextlib.suppress(Exception):
                client.cancel(futures + [shared_f])

    def close(self) -> None:
        with _signals_deferred():
            with contextlib.suppress(Exception):
                if self._client is not None:
                    self._client.close(timeout=10)
            with contextlib.suppress(Exception):
                if self._cluster is not None:
                    self._cluster.close(timeout=20)
            self._client = self._cluster = None


@contextlib.contextmanager
def _signals_deferred() -> Iterator[None]:
    """SIGINT and SIGTERM wait until the block is left, then act as they
    would have.  Dask's synchronous calls wait on its event loop thread;
    interrupted in the middle they leave half-made clients whose finalizers
    hang the interpreter's exit, so they are never interrupted."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got: list[int] = []

    def hold(signum, frame) -> None:
        got.append(signum)

    old = {s: signal.signal(s, hold) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        for s in dict.fromkeys(got):
            signal.raise_signal(s)
