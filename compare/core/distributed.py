"""Run independent tasks serially or through Dask distributed, results in input order.

The renders of a sweep are independent of each other, and so are the render calls of one
reference pass (given their seeds), so ``run``/``report``/``stability`` and the reference's
passes map a picklable, module-level function over a list of task descriptions. Three back ends:

-   ``scheduler=None``: serial, in this process (the default of the library; no Dask import).
-   ``scheduler="local"``: a :class:`dask.distributed.LocalCluster` on the loopback interface
    (``127.0.0.1``), ``processes`` worker processes (default 2) with one thread each, started
    for this call and closed afterwards. No dashboard is opened (nothing listens beyond loopback).
-   any other string: the address of an existing scheduler (``tcp://host:8786``), used through
    :class:`dask.distributed.Client` and left running.

Results are identical to the serial run as long as ``fn`` is deterministic given its item:
every task is submitted with ``pure=False`` (no result sharing between equal-looking items)
and gathered in submission order. Worker processes do not share global state with the caller;
``fn`` must get everything it needs through its argument (seeds included).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any, TypeVar

from compare.core.errors import InputError

T = TypeVar("T")
R = TypeVar("R")

#: Worker processes of ``scheduler="local"``: the CI machine has 2 cores.
DEFAULT_LOCAL_PROCESSES = 2
#: Seconds to wait for an existing scheduler before reporting the address as unreachable.
CONNECT_TIMEOUT_S = 10


def map_tasks(fn: Callable[[T], R], items: Iterable[T], *, scheduler: str | None = None,
              processes: int | None = None) -> list[R]:
    """Apply ``fn`` to each item and return the results in the order of ``items``.

    Parameters
    ----------
    fn
        A module-level (picklable) function of one argument. Exceptions it raises are re-raised
        here unchanged (Dask ships the original exception back), so a
        :class:`compare.core.errors.CompareError` in a worker still becomes exit code 2 in the CLI.
    items
        The task descriptions (picklable when a scheduler is used).
    scheduler
        ``None`` (serial, in process), ``"local"`` (a loopback LocalCluster for this call) or
        the address of an existing Dask scheduler.
    processes
        Worker processes for ``"local"`` (>= 1, default 2); ignored otherwise.

    Returns
    -------
    list
        ``[fn(item) for item in items]``, whatever the back end.
    """
    tasks: Sequence[T] = list(items)
    if processes is not None and (not isinstance(processes, int) or processes < 1):
        raise InputError(f"processes must be an integer >= 1, got {processes!r}")
    if scheduler is None or scheduler == "serial":
        return [fn(item) for item in tasks]
    if not isinstance(scheduler, str) or not scheduler.strip():
        raise InputError(f"scheduler must be None, 'local' or a Dask scheduler address "
                         f"(tcp://host:port), got {scheduler!r}")
    if not tasks:
        return []
    if scheduler == "local":
        return _map_local(fn, tasks, processes or DEFAULT_LOCAL_PROCESSES)
    return _map_remote(fn, tasks, scheduler)


def _gather(client: Any, fn: Callable[[T], R], tasks: Sequence[T]) -> list[R]:
    # pure=False: two equal items are still two renders (timings are per task), and a key
    # collision can never hand one task's result to another.
    futures = client.map(fn, tasks, pure=False)
    return list(client.gather(futures))


def local_cluster(processes: int = DEFAULT_LOCAL_PROCESSES):
    """A :class:`dask.distributed.LocalCluster` that listens on loopback only.

    ``processes`` worker processes with one thread each (renders are CPU-bound numpy/LLVM work
    and release no GIL worth sharing). The scheduler's HTTP server (health and metrics routes,
    always started by distributed) is bound to ``127.0.0.1`` on a free port, and no dashboard is
    served. Use it as a context manager; its ``scheduler_address`` works as ``scheduler=``.
    """
    from dask.distributed import LocalCluster

    return LocalCluster(n_workers=processes, threads_per_worker=1, processes=True, host="127.0.0.1",
                        dashboard_address=None,
                        scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"})


@contextmanager
def scheduler_session(scheduler: str | None, processes: int | None = None) -> Iterator[str | None]:
    """Resolve ``scheduler`` once for several :func:`map_tasks` calls.

    ``"local"`` starts one loopback cluster (:func:`local_cluster`) for the whole ``with`` block
    and yields its address, so that a run of many scenes does not start a cluster per scene;
    ``None`` and addresses are yielded unchanged.
    """
    if scheduler != "local":
        yield scheduler
        return
    with local_cluster(processes or DEFAULT_LOCAL_PROCESSES) as cluster:
        yield cluster.scheduler_address


@contextmanager
def task_mapper(scheduler: str | None, processes: int | None = None
                ) -> Iterator[Callable[[Callable[[T], R], Sequence[T]], list[R]]]:
    """A ``map(fn, items) -> [fn(item), ...]`` that keeps one Dask client for a ``with`` block.

    For many small maps in a row (the passes of one reference render): connecting a client
    per map would cost a round trip each. ``None``: serial, in process; ``"local"``: a loopback
    cluster for the block (:func:`scheduler_session`); an address: that scheduler. Results come
    back in the order of ``items``, as :func:`map_tasks`.
    """
    if scheduler is None or scheduler == "serial":
        yield lambda fn, items: [fn(item) for item in items]
        return
    if not isinstance(scheduler, str) or not scheduler.strip():
        raise InputError(f"scheduler must be None, 'local' or a Dask scheduler address "
                         f"(tcp://host:port), got {scheduler!r}")
    with scheduler_session(scheduler, processes) as address, _connect(address) as client:
        yield lambda fn, items: _gather(client, fn, list(items))


def _connect(address: str):
    from dask.distributed import Client

    try:
        return Client(address, timeout=f"{CONNECT_TIMEOUT_S}s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError(f"--scheduler {address!r}: cannot connect to a Dask scheduler within "
                         f"{CONNECT_TIMEOUT_S} s ({exc}); give tcp://host:port of a running "
                         f"`dask scheduler`, or 'local'") from None


def _map_local(fn: Callable[[T], R], tasks: Sequence[T], processes: int) -> list[R]:
    from dask.distributed import Client

    with local_cluster(min(processes, len(tasks))) as cluster, Client(cluster) as client:
        return _gather(client, fn, tasks)


def _map_remote(fn: Callable[[T], R], tasks: Sequence[T], address: str) -> list[R]:
    with _connect(address) as client:
        return _gather(client, fn, tasks)
