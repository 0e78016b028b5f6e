"""Where the whole `cosim run`s of a study or a comparison go: one after another here, a few at once on this
machine, or to the workers of a Dask cluster (`dask.distributed`, the optional extra `cluster`).

Every backend runs the same worker-side function, `run_task`: it writes the variant's scene, resolved on the
master (every path in it absolute), beside the run's log, starts `python -m cosim.cli run ...` on it, waits
for it and returns plain data (exit status, the run's summary, its wall time, the CPU time of its process tree
and the worker's name), so what reaches the CSV does not depend on where the run went."""
from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Callable

from cosim_common.scene import SceneError

CLUSTER_EXTRA = "pip install 'dem-fem-cosim[cluster]'"
CONNECT_TIMEOUT_S = 10.0
# A variant whose worker dies is run once more; a second death is the variant's failure. Our LocalCluster's
# scheduler is set so; another scheduler keeps its own `distributed.scheduler.allowed-failures` (reported).
# Worker saturation 1: a worker holds only the run it is running, so the others wait at the scheduler for
# whichever worker is free first, and a worker's death counts against that run alone (Dask counts it against
# every task the worker held).
SCHEDULER_CONFIG = {"distributed.scheduler.allowed-failures": 1, "distributed.scheduler.worker-saturation": 1.0}
# How often the worker looks whether its run has ended: a blocking wait could not keep the run's time limit.
POLL_S = 0.05


@dataclass
class Task:
    name: str
    scene: str  # the variant's scene as TOML, its overrides applied and its paths made absolute on the master
    argv: list[str]  # the options of its `cosim run` (absolute paths: a worker may start in another directory)
    out: str  # the run's results directory, where its summary.json appears
    log: str


def run_task(scene: str, argv: list[str], out: str, log: str, timeout_s: float | None, worker: str) -> dict:
    """One whole run, on whichever worker: plain data in and out (a Dask worker imports this module by name)."""
    os.makedirs(os.path.dirname(log), exist_ok=True)
    scene_file = os.path.splitext(log)[0] + ".scene.toml"
    with open(scene_file, "w") as f:
        f.write(scene)
    started = time.perf_counter()
    with open(log, "w") as f:
        # --die-with-parent: a worker that dies takes its run (and the run its solvers) along, so that a
        # retry elsewhere never shares the results directory with an orphan
        proc = subprocess.Popen([sys.executable, "-m", "cosim.cli", "run", scene_file, *argv, "--die-with-parent",
                                 str(os.getpid())], stdout=f, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    status, usage, timed_out = _wait(proc, timeout_s)
    wall = time.perf_counter() - started
    result = {"wall_time_s": wall, "cpu_time_s": usage.ru_utime + usage.ru_stime,
              "worker": worker, "summary": None, "failure": ""}
    if timed_out:
        result["failure"] = f"stopped after the time limit of {timeout_s:g} s"
    elif status != 0:
        result["failure"] = f"exit {status}: {_last_line(log)}"
    else:
        with open(os.path.join(out, "summary.json")) as f:
            result["summary"] = json.load(f)
    return result


def run_task_on_dask_worker(scene: str, argv: list[str], out: str, log: str, timeout_s: float | None) -> dict:
    from distributed import get_worker
    name = get_worker().name
    # a LocalCluster numbers its workers; `dask worker` names them by address unless given --name
    label = name if isinstance(name, str) else f"dask-{name}"
    return run_task(scene, argv, out, log, timeout_s, f"{socket.gethostname()}/{label}")


def _wait(proc: subprocess.Popen, timeout_s: float | None):
    """The exit code, the resource usage of the run's process tree (its solvers are its reaped children, so
    wait4 counts them) and whether the time limit stopped it."""
    deadline = None if timeout_s is None else time.monotonic() + timeout_s
    timed_out = False
    while True:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            break
        if deadline is not None and time.monotonic() > deadline and not timed_out:
            proc.send_signal(signal.SIGKILL)
            timed_out = True
        time.sleep(POLL_S)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return proc.returncode, usage, timed_out


def _last_line(log: str) -> str:
    try:
        with open(log, errors="replace") as f:
            lines = f.read().strip().splitlines()
    except OSError:
        return ""
    return lines[-1] if lines else ""


Report = Callable[[Task, dict], None]


class LocalPool:
    """Runs on this machine, `jobs` at once (each run is a process tree of its own: threads suffice to wait)."""

    local = True
    lost = ""   # a pool of this process's own cannot go away

    def __init__(self, jobs: int):
        self.jobs = jobs
        self.description = "one after another" if jobs == 1 else f"{jobs} at once in a local pool"

    def run(self, tasks: list[Task], timeout_s: float | None, report: Report) -> dict[str, dict]:
        host = socket.gethostname()

        def one(task: Task) -> dict:
            return run_task(task.scene, task.argv, task.out, task.log, timeout_s,
                            f"{host}/{threading.current_thread().name}")

        results = {}
        with ThreadPoolExecutor(max_workers=self.jobs, thread_name_prefix="local") as pool:
            futures = {pool.submit(one, task): task for task in tasks}
            for future in as_completed(futures):
                task = futures[future]
                results[task.name] = future.result()
                report(task, results[task.name])
        return results

    def close(self) -> None:
        pass


class DaskCluster:
    """Runs on the workers of a Dask scheduler: ours (a LocalCluster) or the one at an address."""

    def __init__(self, client, cluster=None):
        self.client = client
        self.cluster = cluster
        self.lost = ""   # why the runs stopped coming back: the scheduler went away (one line)
        self.address = client.scheduler.address
        self.worker_deaths_allowed = client.run_on_scheduler(_allowed_failures)
        self.local = cluster is not None
        where = "a local Dask cluster" if self.local else "the Dask scheduler"
        self.jobs = workers = len(client.scheduler_info(n_workers=-1)["workers"])
        retries = {0: "not retried", 1: "retried once"}.get(self.worker_deaths_allowed,
                                                            f"retried up to {self.worker_deaths_allowed} times")
        self.description = (f"on {where} at {self.address} ({workers} workers; a run whose worker dies is "
                            f"{retries})")

    @classmethod
    def connect(cls, address: str) -> DaskCluster:
        distributed = _import_distributed("--cluster")
        _check_scheduler(address)
        return cls(distributed.Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False))

    @classmethod
    def start_local(cls, jobs: int) -> DaskCluster:
        import dask
        import distributed
        with dask.config.set(SCHEDULER_CONFIG):
            cluster = distributed.LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                               dashboard_address=None)
        return cls(distributed.Client(cluster, set_as_default=False), cluster)

    def run(self, tasks: list[Task], timeout_s: float | None, report: Report) -> dict[str, dict]:
        from distributed import as_completed as completed
        # a key of its own each time: the same study twice is two studies, not results looked up;
        # retries=0: a failing run returns its failure, so only a worker's death makes the scheduler rerun it
        futures = {self.client.submit(run_task_on_dask_worker, t.scene, t.argv, t.out, t.log, timeout_s,
                                      key=f"cosim-run-{t.name}-{os.getpid()}-{time.time_ns()}", retries=0): t
                   for t in tasks}
        results = {}
        gone = f"not run: the Dask scheduler at {self.address} went away"
        for future in completed(futures, loop=self.client.loop):
            task = futures[future]
            try:
                results[task.name] = future.result()
            except Exception as exc:  # a worker that died too often, a lost scheduler: the variant's failure
                results[task.name] = {"wall_time_s": None, "cpu_time_s": None, "worker": "",
                                      "summary": None, "failure": self._failure(exc)}
                if self._scheduler_gone(exc):
                    # a run that ended before its answer could come back left its summary where the master
                    # reads it (a study's directory is emptied before it starts, so it is this run's)
                    summary = _summary_if_ended(task.out)
                    results[task.name].update(summary=summary, failure="" if summary else gone)
            report(task, results[task.name])
        not_run = sum(r["failure"] == gone for r in results.values())
        if not_run:
            self.lost = (f"the Dask scheduler at {self.address} went away: {len(tasks) - not_run} of {len(tasks)} "
                         f"runs had ended, their results are kept; {not_run} not run")
        return results

    def _scheduler_gone(self, exc: Exception) -> bool:
        """The client lost its scheduler: it cancels every future it still waits for (the workers' runs
        go on to their end, the results they write are not collected)."""
        return "scheduler-connection-lost" in str(exc) or self.client.status != "running"

    def _failure(self, exc: Exception) -> str:
        from distributed import KilledWorker
        if isinstance(exc, KilledWorker):
            return f"the worker running it died {self.worker_deaths_allowed + 1} times (KilledWorker)"
        return _first_line(exc)

    def close(self) -> None:
        if self.lost:
            # a scheduler that is gone cannot answer the goodbye: a second for it, then on
            with contextlib.suppress(TimeoutError, OSError):
                self.client.close(timeout=1)
            if self.cluster is not None:
                with contextlib.suppress(TimeoutError, OSError):
                    self.cluster.close(timeout=1)
            return
        self.client.close(timeout=CONNECT_TIMEOUT_S)
        if self.cluster is not None:
            self.cluster.close(timeout=CONNECT_TIMEOUT_S)


def _summary_if_ended(out: str) -> dict | None:
    """The summary of a run that ended well (a run stopped by an error writes one with the error in it)."""
    try:
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)
    except (OSError, ValueError):
        return None
    return None if "error" in summary else summary


def _check_scheduler(address: str) -> None:
    """Asks the address who it is before a Client is made: a Client that fails to connect holds its caller up
    another 20 s closing itself, and whatever else answers there (a proxy, a web server) is no scheduler."""
    import asyncio

    import distributed

    async def identity() -> dict:
        async with distributed.rpc(address, timeout=CONNECT_TIMEOUT_S) as scheduler:
            return await scheduler.identity()
    try:
        reply = asyncio.run(asyncio.wait_for(identity(), CONNECT_TIMEOUT_S))
    except ValueError as exc:  # no scheme, no port: the address itself
        raise SceneError(f"--cluster {address}: {exc}") from None
    except TimeoutError:
        raise SceneError(f"--cluster {address}: no Dask scheduler answered there within {CONNECT_TIMEOUT_S:g} s")\
            from None
    except OSError as exc:  # refused (Dask tries again until its timeout), no such host
        raise SceneError(f"--cluster {address}: no Dask scheduler answered there ({_first_line(exc)})") from None
    except Exception as exc:  # an answer in no protocol of Dask's (a proxy, a web server)
        raise SceneError(f"--cluster {address}: what answers there is no Dask scheduler ({_first_line(exc)})")\
            from None
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        raise SceneError(f"--cluster {address}: what answers there is no Dask scheduler")


def _first_line(exc: Exception) -> str:
    return f"{type(exc).__name__}: {exc}".strip().splitlines()[0]


def _allowed_failures(dask_scheduler) -> int:
    return dask_scheduler.allowed_failures


def _import_distributed(option: str):
    try:
        import distributed
    except ImportError:
        raise SceneError(f"{option} needs dask.distributed, which is not installed: {CLUSTER_EXTRA}") from None
    return distributed


def dask_available() -> bool:
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


def open_backend(jobs: int, cluster: str | None):
    """Before anything is written: a scheduler that does not answer, or --cluster without the extra, is a
    one-line error here."""
    if jobs < 1:
        raise SceneError(f"--jobs must be >= 1, got {jobs}")
    if cluster is not None:
        return DaskCluster.connect(cluster)
    if jobs > 1 and dask_available():
        return DaskCluster.start_local(jobs)
    return LocalPool(jobs)
