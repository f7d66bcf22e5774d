"""Training many library entries at once: worker processes by default, a Ray cluster on request.

Each entry is an independent job (:func:`recospec.train.trainer.train` on one
:class:`~recospec.train.config.TrainConfig`), so scheduling is the engines' business, not ours:
``backend="process"`` uses :class:`concurrent.futures.ProcessPoolExecutor` (spawned workers,
one torch thread each; ``workers`` defaults to the machine's cores, at most 2 here), and
``backend="ray"`` submits one Ray task per entry (``num_cpus=1``) to the cluster at
``ray_address`` (or the ``RAY_ADDRESS`` environment variable; ``"auto"`` finds a running one),
else to a private single-node Ray instance started here with ``workers`` CPUs (``ray_local``
forces that; the tests use it). Ray 2.61 removed the in-process ``local_mode``, so the tests
run real Ray workers on this machine.

A failed job does not stop the others: :func:`train_many` returns one :class:`JobResult` per
config, with the entry or the error text.
"""

from __future__ import annotations

import os
import sys
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from multiprocessing import get_context

from recospec.errors import UsageError
from recospec.train.config import TrainConfig
from recospec.train.trainer import DEFAULT_BASE

BACKENDS = ("process", "ray")


@dataclass(frozen=True)
class JobResult:
    config: TrainConfig
    path: str | None = None
    steps: int = 0
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


def _run_job(config: TrainConfig, base: str, device: str = "cpu") -> JobResult:
    from recospec.errors import RecoError
    from recospec.train.trainer import train

    try:
        entry = train(config, base=base, device=device)
    except RecoError as exc:  # ours: the message says what and how to fix it
        return JobResult(config, error=str(exc))
    except Exception as exc:  # noqa: BLE001 - reported per job; the other jobs go on
        detail = traceback.format_exc(limit=6)
        return JobResult(config, error=f"{type(exc).__name__}: {exc}\n{detail}")
    return JobResult(config, str(entry.path), entry.steps)


def default_workers() -> int:
    return max(1, min(2, os.cpu_count() or 1))


def train_many(configs: Sequence[TrainConfig], *, backend: str = "process",
               workers: int | None = None, base: str = DEFAULT_BASE,
               on_done: Callable[[JobResult], None] | None = None,
               ray_address: str | None = None, ray_local: bool = False,
               device: str = "cpu") -> list[JobResult]:
    """Train every config; results in the order of ``configs``.

    Two configs for one entry would train it twice at once: refused before anything starts.
    """
    if backend not in BACKENDS:
        raise UsageError(f"expected --backend in {', '.join(BACKENDS)}, found {backend!r}")
    if not configs:
        return []
    seen: set = set()
    repeated = sorted({c.key.label() for c in configs if c.key in seen or seen.add(c.key)})
    if repeated:
        raise UsageError(f"expected each library entry once, found {', '.join(repeated)} "
                         "more than once (repeated --failure, --variant or --seed values)")
    if backend == "ray":
        return _with_ray(configs, base, on_done, ray_address, ray_local, workers, device)
    workers = workers or default_workers()
    results: dict[int, JobResult] = {}
    if workers == 1:
        for i, c in enumerate(configs):
            results[i] = _run_job(c, base, device)
            if on_done:
                on_done(results[i])
        return [results[i] for i in range(len(configs))]
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
        futures = {pool.submit(_run_job, c, base, device): i for i, c in enumerate(configs)}
        for future in as_completed(futures):
            i = futures[future]
            try:
                results[i] = future.result()
            except Exception as exc:  # noqa: BLE001 - a worker that died (killed, out of memory)
                results[i] = JobResult(configs[i], error=f"worker failed: {exc!r}")
            if on_done:
                on_done(results[i])
    return [results[i] for i in range(len(configs))]


def _with_ray(configs, base, on_done, address, local, workers, device) -> list[JobResult]:
    try:
        import ray
    except ModuleNotFoundError:
        raise UsageError("expected Ray for --backend ray, found it missing: "
                         "pip install 'recospec[ray]'") from None
    started = False
    if not ray.is_initialized():
        address = None if local else (address or os.environ.get("RAY_ADDRESS"))
        if address:
            ray.init(address=address, include_dashboard=False)
        else:  # a private single-node cluster; its workers import what this process imports
            ray.init(num_cpus=workers or default_workers(), include_dashboard=False,
                     runtime_env={"env_vars": {"PYTHONPATH": os.pathsep.join(sys.path)}})
        started = True
    try:
        remote = ray.remote(num_cpus=1)(_run_job)
        refs = [remote.remote(c, base, device) for c in configs]
        index = {ref: i for i, ref in enumerate(refs)}
        results: dict[int, JobResult] = {}
        pending = list(refs)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for ref in ready:
                i = index[ref]
                try:
                    results[i] = ray.get(ref)
                except Exception as exc:  # noqa: BLE001 - a task that crashed in its worker
                    results[i] = JobResult(configs[i], error=f"ray task failed: {exc!r}")
                if on_done:
                    on_done(results[i])
        return [results[i] for i in range(len(configs))]
    finally:
        if started:
            ray.shutdown()
