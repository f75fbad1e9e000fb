# SPDX-License-Identifier: MIT
"""Where the sweeps' independent work items run: in this process, in a local process pool, or on
a Dask distributed cluster (``--scheduler ADDRESS``), behind one interface.

An :class:`Executor` maps a module-level function over work items and yields the results as they
finish (:meth:`Executor.imap_unordered`); callers put each result back in its place by the index
it carries, so the order of completion never shows in a result. Work items are deterministic
(every run is seeded by its spec), so a sweep gives bit-identical results on any of them.

``shared`` is data every item reads (the identified runs a tune matrix is scored on): the local
pool forks after it is set, so its workers read it from this process's memory; Dask sends it to
each worker once (``Client.scatter(broadcast=True)``), not once per item.

* :class:`InProcess` (``jobs=1``): plain ``map``; nothing is pickled.
* :class:`LocalPool` (``jobs>1``, the default): a ``multiprocessing`` pool, fork where the
  platform has it, opened on first use and kept for the executor's life (one pool for the
  reference and the protocol runs of an experiment); a call with ``shared`` forks a pool of its
  own.
* :class:`DaskExecutor` (``scheduler=ADDRESS``): a ``distributed.Client`` connected to a running
  scheduler (``dask scheduler``, ``dask worker ADDRESS``, or a ``distributed.LocalCluster``);
  the workers need this ``tvid`` installed (the same version: the simulator's results depend on
  numpy's streams). Dask is the optional extra ``tvid[dist]``.

Dask rather than Ray: its ``Client`` keeps the ``concurrent.futures`` model the pool already
has (``map`` / ``as_completed`` over picklable functions), it is pure Python (pip wheels of a
few MB, no object store or raylet daemons to start), and a cluster is a scheduler and workers
started by one command each, or a ``LocalCluster`` in a test.
"""
from __future__ import annotations

import multiprocessing as mp
from typing import Any, Callable, Iterable, Iterator, Optional

__all__ = ["Executor", "InProcess", "LocalPool", "DaskExecutor", "make_executor", "pool_context"]

CONNECT_TIMEOUT = 30.0    # s to reach the scheduler of --scheduler
_NO_SHARED = object()
_SHARED: dict = {}        # what a forked pool's workers read (set before they fork)


def _call(fn: Callable, item: Any, shared: Any = _NO_SHARED):
    return fn(item) if shared is _NO_SHARED else fn(item, shared)


def _call_forked(args):
    fn, item, key = args
    return fn(item) if key is None else fn(item, _SHARED[key])


class Executor:
    """Maps a module-level function over work items; a context manager (closes what it opened)."""

    #: worker slots (processes or Dask threads): how many items can run at once
    workers: int = 1
    #: what runs the items, for reports ("in-process", "2 local processes", "dask tcp://...")
    where: str = "in-process"

    def imap_unordered(self, fn: Callable, items: Iterable, shared: Any = _NO_SHARED) -> Iterator:
        """``fn(item)`` (or ``fn(item, shared)``) for every item, yielded as each finishes."""
        raise NotImplementedError

    def map(self, fn: Callable, items: Iterable, shared: Any = _NO_SHARED) -> list:
        """``fn(item)`` (or ``fn(item, shared)``) for every item, in the items' order."""
        items = list(items)
        done = dict(self.imap_unordered(_Indexed(fn), list(enumerate(items)), shared))
        return [done[i] for i in range(len(items))]

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class _Indexed:
    """``fn`` applied to the item of an ``(index, item)`` pair, returning ``(index, result)``."""

    def __init__(self, fn: Callable):
        self.fn = fn

    def __call__(self, pair, shared: Any = _NO_SHARED):
        i, item = pair
        return i, _call(self.fn, item, shared)


class InProcess(Executor):
    def imap_unordered(self, fn, items, shared=_NO_SHARED):
        return (_call(fn, item, shared) for item in items)


def pool_context():
    """The multiprocessing context of local pools: fork where the platform has it, else spawn."""
    methods = mp.get_all_start_methods()
    return mp.get_context("fork" if "fork" in methods else "spawn")


class LocalPool(Executor):
    def __init__(self, jobs: int):
        self.workers = max(1, int(jobs))
        self.where = f"{self.workers} local processes"
        self._pool = None

    def imap_unordered(self, fn, items, shared=_NO_SHARED):
        items = list(items)
        if shared is _NO_SHARED:
            if self._pool is None:
                self._pool = pool_context().Pool(self.workers)
            yield from self._pool.imap_unordered(_call_forked, [(fn, it, None) for it in items])
            return
        if pool_context().get_start_method() != "fork":      # spawned workers cannot see _SHARED
            with pool_context().Pool(min(self.workers, max(1, len(items)))) as pool:
                yield from pool.imap_unordered(_Shared(fn, shared), items)
            return
        key = id(shared)
        _SHARED[key] = shared
        try:
            with pool_context().Pool(min(self.workers, max(1, len(items)))) as pool:
                yield from pool.imap_unordered(_call_forked, [(fn, it, key) for it in items])
        finally:
            _SHARED.pop(key, None)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.close()
            self._pool.join()
            self._pool = None


class _Shared:
    def __init__(self, fn, shared):
        self.fn, self.shared = fn, shared

    def __call__(self, item):
        return self.fn(item, self.shared)


class DaskExecutor(Executor):
    def __init__(self, address: str, timeout: Optional[float] = None):
        try:
            from distributed import Client
        except ImportError:
            raise RuntimeError("--scheduler needs Dask distributed: pip install 'tvid[dist]'") from None
        self.address = address
        self._client = Client(address, timeout=CONNECT_TIMEOUT if timeout is None else timeout,
                              set_as_default=False)
        self.workers = max(1, sum(self._client.nthreads().values()))
        self.where = f"dask {address} ({self.workers} worker threads)"

    def imap_unordered(self, fn, items, shared=_NO_SHARED):
        from distributed import as_completed

        items = list(items)
        if not items:
            return
        kw = {}
        if shared is not _NO_SHARED:
            kw["shared"] = self._client.scatter([shared], broadcast=True, hash=False)[0]
        futs = self._client.map(_call, [fn] * len(items), items, pure=False, **kw)
        try:
            for _, res in as_completed(futs, loop=self._client.loop, with_results=True):
                yield res
        finally:
            for fut in futs:
                fut.cancel()
            if kw:
                kw["shared"].release()

    def close(self) -> None:
        self._client.close()


def make_executor(jobs: int = 1, scheduler: Optional[str] = None) -> Executor:
    """The executor of ``--jobs N`` / ``--scheduler ADDRESS`` (the scheduler wins when given)."""
    if scheduler:
        return DaskExecutor(scheduler)
    return LocalPool(jobs) if int(jobs) > 1 else InProcess()
