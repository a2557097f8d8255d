"""Rendering worker processes: a ``concurrent.futures.ProcessPoolExecutor`` whose workers are
forked from a worker server that has imported ``WORKER_MODULES`` once.

    start_worker_server()                     # early: the server imports while this process works
    pool = worker_pool(1, initializer, initargs)
    future = pool.submit(task)                # task and initializer live in WORKER_MODULES

Forked from that clean server (no OpenGL context, no threads), a worker starts in milliseconds
instead of re-importing torch and torchrl. Every worker ignores Ctrl-C (this process handles
it and stops them) and exits at once when this process dies (SIGKILL included), so that a
killed recording leaves no orphans. Only the standard library is imported here, so that the
command line can start the server before its own heavy imports.
"""

import multiprocessing
import os
import signal
import threading
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import forkserver, spawn
from multiprocessing.context import ForkServerContext, ForkServerProcess

WORKER_MODULES = ["data_gen.recording"]  # imported once by the worker server, before any fork
WORKER_NAME = "data_gen-render-worker"  # the name of every rendering worker process
_STDLIB_PREPARATION_DATA = spawn.get_preparation_data


class _WorkerProcess(ForkServerProcess):
    """A process forked from the worker server, named ``WORKER_NAME`` (see :func:`_preparation_data`)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **{**kwargs, "name": WORKER_NAME})


class _WorkerContext(ForkServerContext):
    """The ``forkserver`` start method, making :class:`_WorkerProcess` processes."""

    Process = _WorkerProcess


def start_worker_server(wait: bool = False) -> None:
    """Start the process that forks rendering workers, importing ``WORKER_MODULES`` once.

    Call it early (the CLI does, before its own heavy imports) to overlap the server's imports
    with other work; later calls do nothing.

    Arguments:
        wait: return only once the server has finished its imports (forks a no-op process).
    """
    forkserver.set_forkserver_preload(WORKER_MODULES)
    spawn.get_preparation_data = _preparation_data  # see _preparation_data
    forkserver.ensure_running()
    if wait:
        process = _WorkerContext().Process(target=os.getpid)
        process.start()
        process.join()


def _preparation_data(name: str) -> dict:
    """``multiprocessing.spawn.get_preparation_data``, except that a process named
    ``WORKER_NAME`` is not told to import the parent's main module before it starts.

    multiprocessing makes every forkserver child re-import the parent's ``__main__`` (its
    ``init_main_from_*`` entries), in case the target lives there. The workers' initializer
    and tasks live in ``WORKER_MODULES``, which the server has imported; under ``python
    train.py`` the re-import of train.py (Lightning, the models) delayed each worker by
    2.5-6 s. ``ProcessPoolExecutor`` starts its workers the same way, so it needs this too.
    Other processes are left as multiprocessing makes them.
    """
    data = _STDLIB_PREPARATION_DATA(name)
    if name.startswith(WORKER_NAME):
        data.pop("init_main_from_name", None)
        data.pop("init_main_from_path", None)
    return data


def worker_pool(processes: int, initializer: Callable, initargs: tuple) -> ProcessPoolExecutor:
    """A pool of ``processes`` rendering workers forked from the worker server (started now if
    it is not running), each running ``initializer(*initargs)`` first.

    The workers start on the first ``submit``, which waits for the server's imports (seconds
    the first time in a process): submit from a thread to work meanwhile.
    """
    start_worker_server()
    return ProcessPoolExecutor(processes, mp_context=_WorkerContext(), initializer=_start_worker,
                               initargs=(initializer, initargs))


def _start_worker(initializer: Callable, initargs: tuple) -> None:
    """Set up a rendering worker: ignore Ctrl-C, exit when the parent does, then ``initializer``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_with_parent, name="exit-with-parent", daemon=True).start()
    initializer(*initargs)


def _exit_with_parent() -> None:
    """Wait until the parent process has ended, then end this one (an idle pool worker would
    otherwise wait for its next task for ever)."""
    multiprocessing.parent_process().join()
    os._exit(1)
