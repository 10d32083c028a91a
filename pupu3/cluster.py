"""The Dask side of a sweep: its log lines kept off the terminal, and a local cluster that
closes without a worker being killed.

**Where Dask's log lines come from.** ``distributed`` logs through stream handlers on stderr
that it sets up when it is imported, in every process that imports it. A sweep on a local
cluster has two kinds: this process (the scheduler, the nannies and the client all run here,
so the nannies' ``distributed.nanny - WARNING`` lines are printed by this process), and one
worker process per worker. A worker process is *spawned* (a fresh interpreter): it sets up its
logging from dask's configuration as it finds it at import, the YAML files and the ``DASK_*``
environment variables it inherits, never from this process's in-memory configuration (the
nanny hands that over only after the import) nor its logger levels. So this process's loggers
are set here, and the workers receive theirs as ``DASK_DISTRIBUTED__LOGGING`` in their
environment; ``silence_logs`` of the cluster covers the workers' handlers as well. Dask also
raises Python warnings (the scheduler's "Port 8787 is already in use", three lines, when a
second sweep runs on the machine): the scheduler is given a free port, and the warnings Dask
raises from its own modules are ignored in this process.

**Why a worker got killed.** A nanny closes its worker by asking it to stop, and kills it if it
is still alive after 0.8 of the nanny's close timeout (5 s by default: "Worker process still
alive after 4.0 seconds, killing"). A worker asked to stop first waits for the case it is
running (its executor), which on Ctrl-C is any case in progress, and on a loaded machine even an
idle worker can take more than 4 s to stop. The sweep's nanny does neither: it does not wait
for a running case (a case cut short is not wanted: this process writes the rows, and a resumed
sweep runs it again), and it gives a stopping worker :data:`WORKER_STOP_TIMEOUT`.
"""

from __future__ import annotations

import contextlib
import logging
import os
import warnings
from collections.abc import Iterator

QUIET = logging.CRITICAL + 1
"""A level above every level Dask logs at: no record passes it."""

VERBOSE = logging.INFO
"""The level of Dask's log lines with ``--verbose``: what the cluster does, warnings, errors."""

LOGGER_ROOTS = ("distributed", "dask", "tornado", "bokeh")
"""The loggers of Dask and of the libraries it logs through (each with its descendants)."""

WORKER_LOGGING_ENV = "DASK_DISTRIBUTED__LOGGING"
"""The environment variable of dask's ``distributed.logging`` setting, read by a spawned worker
as it imports distributed."""

WORKER_STOP_TIMEOUT = 30.0
"""[s] the nanny's close timeout: it waits 0.8 of it for a stopping worker (which has nothing
left to wait for) before killing it. Long, for a loaded machine; a stop takes about a second."""

CLOSE_TIMEOUT = 120.0
"""[s] the longest wait for the whole local cluster to close (every nanny stops its worker at
once: 1.8 :data:`WORKER_STOP_TIMEOUT` at worst, then the scheduler)."""


def _dask_loggers() -> list[logging.Logger]:
    """The roots of :data:`LOGGER_ROOTS`, and every existing descendant with a level of its own
    (``distributed.client`` and ``distributed.gc`` get one when distributed is imported): the
    others take the level of their root."""
    names = set(LOGGER_ROOTS)
    for name, item in logging.root.manager.loggerDict.items():
        if isinstance(item, logging.Logger) and item.level != logging.NOTSET and name.split(".")[0] in LOGGER_ROOTS:
            names.add(name)
    return [logging.getLogger(name) for name in sorted(names)]


def _user_logging_config() -> bool:
    """Whether the user configured distributed's logging themselves (a YAML file or ``DASK_*``)
    in the new style (a logging dictionary with a version) or as a file: our setting, merged
    into theirs, would break it, so theirs is left alone."""
    import dask

    own = dask.config.get("distributed.logging", default=None)
    return dask.config.get("distributed.logging-file-config", default=None) is not None or (
        isinstance(own, dict) and "version" in own)


@contextlib.contextmanager
def dask_logging(verbose: bool = False) -> Iterator[int]:
    """Within the block, no Dask log line reaches stderr (or, ``verbose``, those from INFO up).

    Yields the level for ``LocalCluster(silence_logs=...)``. Sets the levels of this process's
    Dask loggers, ignores the warnings Dask raises from its own modules, and sets the workers'
    environment variable; all are restored when the block ends.
    """
    import distributed  # noqa: F401  (its import sets its loggers' levels: ours must come after)

    if verbose:
        yield VERBOSE
        return
    saved_levels = {logger: logger.level for logger in _dask_loggers()}
    saved_env = os.environ.get(WORKER_LOGGING_ENV)
    for logger in saved_levels:
        logger.setLevel(QUIET)
    if saved_env is None and not _user_logging_config():
        # read by a worker at its import: every logger distributed's logging setting names, quiet
        os.environ[WORKER_LOGGING_ENV] = repr({logger.name: QUIET for logger in saved_levels})
    try:
        with warnings.catch_warnings():
            # a warning Dask raises about itself is one of its lines too (pupu3's CLI would print it
            # as its own); one that Dask points at pupu3's code (its stacklevel) still shows
            warnings.filterwarnings("ignore", module=rf"({'|'.join(LOGGER_ROOTS)})(\.|$)")
            yield QUIET
    finally:
        for logger, level in saved_levels.items():
            logger.setLevel(level)
        if saved_env is None:
            os.environ.pop(WORKER_LOGGING_ENV, None)


def _nanny_class() -> type:
    """:class:`distributed.Nanny` that closes its worker without waiting for a running case and
    with :data:`WORKER_STOP_TIMEOUT` to stop (made on first use: distributed is imported late)."""
    global _SweepNanny
    if _SweepNanny is None:
        from distributed import Nanny

        class SweepNanny(Nanny):
            async def close(self, timeout: float = WORKER_STOP_TIMEOUT, reason: str = "nanny-close") -> str:
                return await super().close(timeout=timeout, reason=reason)

            async def kill(self, timeout: float = WORKER_STOP_TIMEOUT, reason: str = "nanny-kill") -> None:
                if self.process is not None:  # executor_wait=False: the running case is abandoned, not waited for
                    await self.process.kill(timeout=timeout, executor_wait=False, reason=reason)

        _SweepNanny = SweepNanny
    return _SweepNanny


_SweepNanny: type | None = None


@contextlib.contextmanager
def local_client(workers: int, silence_logs: int) -> Iterator:
    """A Client of a new LocalCluster of ``workers`` single-threaded worker processes, closed at
    the end of the block: the client first (its cases are released, so the scheduler starts no
    other), then the cluster, which stops its workers and then the scheduler."""
    import signal

    from distributed import Client, LocalCluster

    # the workers ignore Ctrl-C (an ignored SIGINT survives exec): this process alone handles it,
    # closes the cluster and says so in one line, instead of every worker printing a traceback
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        # the scheduler serves HTTP even without a dashboard, by default on port 8787, and warns on
        # stderr (three lines) when that port is taken, by a second sweep say: any free port will do
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                               scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}, worker_class=_nanny_class(),
                               silence_logs=silence_logs)
    finally:
        signal.signal(signal.SIGINT, previous)
    try:
        client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close(timeout=CLOSE_TIMEOUT)
