"""Where the runs of a sweep or a campaign execute: ``local`` processes (the default, nothing to install)
or ``ray`` (an optional extra: `pip install -e '.[sim,ray]'`), on a local Ray instance or a cluster.

    for result in run_tasks(fn, tasks, engine="local", jobs=J, address=None):
        ...

``fn`` is a module-level function (importable by the workers) called as ``fn(*task)``; it must not
raise (a run's errors belong in its result) and returns a small dict with the task's "seed". Results
come back as they finish, in any order. A worker that dies (a segfault in C, out of memory) gives
``{"seed": …, "error": "worker died: …"}`` instead of stopping the others. Ctrl-C stops every worker
(local: the pool's processes and what they started; ray: the tasks are cancelled) and re-raises.
"""
from __future__ import annotations

import glob
import multiprocessing as mp
import os
import signal
from concurrent.futures import ProcessPoolExecutor, as_completed

ENGINES = ("local", "ray")


class EngineUnavailable(RuntimeError):
    pass


def _main_thread() -> bool:
    import threading
    return threading.current_thread() is threading.main_thread()


def _kill_tree(pid: int) -> None:
    """Stop ``pid`` (so it starts nothing more), kill its descendants, then it: a child a worker was
    talking to (e.g. a library probe on a pipe) must not outlive it and print a BrokenPipe traceback."""
    try:
        os.kill(pid, signal.SIGSTOP)
    except (ProcessLookupError, PermissionError):
        return
    children = []
    for f in glob.glob(f"/proc/{pid}/task/*/children"):
        try:
            with open(f) as fh:
                children += [int(c) for c in fh.read().split()]
        except OSError:
            pass
    for c in children:
        _kill_tree(c)
    try:
        os.kill(pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def _worker_init() -> None:
    """Workers leave Ctrl-C to the parent, which stops them (no traceback per worker)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _died(seed, exc: BaseException) -> dict:
    return {"seed": seed, "passed": False, "failed_checks": [], "fell": None, "metrics": {},
            "error": f"worker died: {type(exc).__name__}: {exc}", "wall_s": 0.0}


def _local(fn, tasks, jobs):
    if jobs == 1:
        for task in tasks:
            yield fn(*task)
        return
    ex = ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("spawn"), initializer=_worker_init)
    try:
        # the workers are spawned by submit(): ignored at exec, Ctrl-C never reaches their start-up
        old = signal.signal(signal.SIGINT, signal.SIG_IGN) if _main_thread() else None
        try:
            futs = {ex.submit(fn, *task): task[1] for task in tasks}
        finally:
            if old is not None:
                signal.signal(signal.SIGINT, old)
        for f in as_completed(futs):
            try:
                r = f.result()
            except Exception as e:  # noqa: BLE001 - a worker died (segfault in C, OOM)
                r = _died(futs[f], e)
            yield r
    except BaseException:
        procs = list((getattr(ex, "_processes", None) or {}).values())
        ex.shutdown(wait=False, cancel_futures=True)
        for p in procs:           # the pool's own workers, by handle, with what they started
            _kill_tree(p.pid)
        for p in procs:
            p.join(5)
        raise
    ex.shutdown(wait=True)


def ray_module():
    """The ray package, or EngineUnavailable with the install line."""
    try:
        import ray
    except ImportError:
        raise EngineUnavailable("--engine ray needs Ray: pip install -e '.[sim,ray]' (or pip install ray)") from None
    return ray


def _ray(fn, tasks, jobs, address):
    ray = ray_module()
    started = False
    if not ray.is_initialized():
        address = address or os.environ.get("RAY_ADDRESS") or None
        kw = dict(include_dashboard=False, log_to_driver=False, configure_logging=False)
        if address is None:
            kw["num_cpus"] = jobs
        ray.init(address=address, **kw)
        started = True
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(fn)
        pending = {remote.remote(*task): task[1] for task in tasks}
        try:
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1)
                ref = ready[0]
                seed = pending.pop(ref)
                try:
                    r = ray.get(ref)
                except Exception as e:  # noqa: BLE001 - a worker died
                    r = _died(seed, e)
                yield r
        except BaseException:
            for ref in pending:
                ray.cancel(ref, force=True)
            raise
    finally:
        if started:
            ray.shutdown()


def run_tasks(fn, tasks: list[tuple], engine: str = "local", jobs: int | None = None, address: str | None = None):
    """Yield ``fn(*task)`` for every task as it finishes; task[1] is its seed (for a dead worker's result).
    ``jobs``: local processes / the CPUs of a local Ray instance (default os.cpu_count())."""
    jobs = max(1, min(int(jobs or os.cpu_count() or 1), max(len(tasks), 1)))
    if engine == "local":
        return _local(fn, tasks, jobs)
    if engine == "ray":
        ray_module()
        return _ray(fn, tasks, jobs, address)
    raise ValueError(f"unknown engine {engine!r} (known: {', '.join(ENGINES)})")
