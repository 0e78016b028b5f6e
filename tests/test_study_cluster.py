"""Studies and comparisons on Dask (issue 17): real LocalClusters with worker processes, a worker killed in the
middle of a run, and the bad inputs that must stop before anything is written."""
import csv
import os
import signal
import socket
import subprocess
import sys
import time

import pytest

from conftest import CONFIGS, ROOT, run_cli

distributed = pytest.importorskip("distributed")
dask = pytest.importorskip("dask")
psutil = pytest.importorskip("psutil")

SCENE = CONFIGS / "flexible_plate.toml"
SHORT = ["--set", "run.end_time=0.02"]
# Where and at what cost a run went: differ from one run to the next, all the rest must not.
RUN_COLUMNS = {"wall_time_s", "process_wall_time_s", "cpu_time_s", "worker", "pareto"}


def read_rows(path):
    return list(csv.DictReader(open(path)))


def results(rows):
    return [{k: v for k, v in r.items() if k not in RUN_COLUMNS} for r in rows]


@pytest.fixture(scope="module")
def cluster():
    """A scheduler of the tests' own (as a user's `dask scheduler` would be) with two worker processes, set as
    README.md says: a run whose worker dies runs once more, a worker holds only the run it runs."""
    from cosim.executors import SCHEDULER_CONFIG
    with dask.config.set(SCHEDULER_CONFIG):
        local = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    client = distributed.Client(local, set_as_default=False)
    yield client
    client.close(timeout=10)
    local.close(timeout=10)


def test_study_through_a_local_dask_cluster_gives_the_sequential_results(tmp_path):
    vary = ["--vary", "coupling.window=1e-2,5e-3", "--vary", "coupling.convergence.tolerance=1e-3,1e-6"]
    seq = run_cli("cosim", "study", str(SCENE), *SHORT, *vary, "--out", str(tmp_path / "seq"), "--quiet")
    assert seq.returncode == 0, seq.stderr
    par = run_cli("cosim", "study", str(SCENE), *SHORT, *vary, "--out", str(tmp_path / "par"), "--jobs", "2")
    assert par.returncode == 0, par.stderr
    assert "on a local Dask cluster" in par.stderr
    assert "(2 workers; a run whose worker dies is retried once)" in par.stderr
    a, b = read_rows(tmp_path / "seq" / "study.csv"), read_rows(tmp_path / "par" / "study.csv")
    assert list(a[0])[-3:] == ["process_wall_time_s", "cpu_time_s", "worker"] and list(a[0]) == list(b[0])
    assert results(a) == results(b)  # the same digits: the runs do not depend on where they went
    assert {r["worker"] for r in b} == {f"{socket.gethostname()}/dask-0", f"{socket.gethostname()}/dask-1"}
    assert {r["worker"] for r in a} == {f"{socket.gethostname()}/local_0"}
    for r in a + b:
        # the process's wall time holds the run's own and its start; its tree's CPU time is at least the DEM's
        assert float(r["process_wall_time_s"]) > float(r["wall_time_s"]) > 0 and float(r["cpu_time_s"]) > 0.5


def running(client, run_dir, deadline):
    """The worker process whose `cosim run` writes into run_dir, and that run's process tree, once the run has
    its solvers."""
    while time.monotonic() < deadline:
        for pid in client.run(os.getpid).values():
            for child in psutil.Process(pid).children():
                try:
                    if str(run_dir) in child.cmdline() and child.children():
                        return pid, [child, *child.children()]
                except psutil.NoSuchProcess:
                    pass
        time.sleep(0.1)
    raise AssertionError(f"no worker started the run into {run_dir}")


def kill_worker(client, run_dir, deadline):
    pid, tree = running(client, run_dir, deadline)
    os.kill(pid, signal.SIGKILL)
    # the run and its solvers go with their worker: a retry never shares the run's directory with them
    _, alive = psutil.wait_procs(tree, timeout=10)
    assert not alive


def test_a_run_whose_worker_dies_runs_again_once(tmp_path, cluster):
    """v02's worker killed in the middle of its run: v02 runs again and succeeds. v01's worker killed in its run
    and again in the retry's: v01 is reported failed, the rest go on."""
    out = tmp_path / "study"
    proc = subprocess.Popen(["cosim", "study", str(SCENE), "--set", "run.end_time=0.05", "--out", str(out),
                             "--vary", "coupling.window=1e-2,7.5e-3,5e-3", "--cluster", cluster.scheduler.address],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True)
    try:
        deadline = time.monotonic() + 120
        kill_worker(cluster, out / "v01", deadline)
        kill_worker(cluster, out / "v02", deadline)
        kill_worker(cluster, out / "v01", deadline)
        stdout, stderr = proc.communicate(timeout=180)
    finally:
        proc.kill()
    assert proc.returncode == 5, stderr
    assert "a run whose worker dies is retried once" in stderr
    rows = {r["variant"]: r for r in read_rows(out / "study.csv")}
    assert rows["v01"]["failed"] == "the worker running it died 2 times (KilledWorker)"
    assert not rows["v02"]["failed"] and not rows["v03"]["failed"] and rows["v03"]["reference"] == "1"
    assert float(rows["v02"]["error"]) > 0 and (out / "v02" / "summary.json").is_file()
    assert rows["v02"]["worker"].startswith(socket.gethostname() + "/dask-")


def test_compare_on_a_cluster_gives_the_sequential_results(tmp_path, cluster):
    modes = ["--modes", "one-way,two-way-implicit", "--quiet"]
    seq = run_cli("cosim", "compare", str(SCENE), *SHORT, *modes, "--out", str(tmp_path / "seq"))
    assert seq.returncode == 0, seq.stderr
    par = run_cli("cosim", "compare", str(SCENE), *SHORT, *modes, "--out", str(tmp_path / "par"),
                  "--cluster", cluster.scheduler.address)
    assert par.returncode == 0, par.stderr
    a, b = read_rows(tmp_path / "seq" / "compare.csv"), read_rows(tmp_path / "par" / "compare.csv")
    assert [r["mode"] for r in b] == ["one-way", "two-way-implicit"]
    assert results(a) == results(b)
    assert all(r["worker"].startswith(socket.gethostname() + "/dask-") for r in b)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("where, expected", [
    (["--cluster", f"tcp://127.0.0.1:{free_port()}"], "no Dask scheduler answered there"),
    (["--cluster", "nonsense"], "--cluster nonsense: missing port number"),
    (["--cluster", "tcp://127.0.0.1:1", "--jobs", "2"], "--jobs and --cluster"),
    (["--jobs", "0"], "--jobs must be >= 1"),
])
def test_bad_cluster_is_a_one_line_error_and_leaves_the_results_alone(tmp_path, where, expected):
    out = tmp_path / "study"
    out.mkdir()
    (out / "earlier.csv").write_text("kept")
    started = time.monotonic()
    proc = run_cli("cosim", "study", str(SCENE), "--out", str(out), "--overwrite", "--vary", "coupling.window=1e-2",
                   *where, timeout=60)
    assert proc.returncode == 2
    err = proc.stderr.strip()
    assert expected in err and len(err.splitlines()) == 1, err
    assert [p.name for p in out.iterdir()] == ["earlier.csv"]
    assert time.monotonic() - started < 30


def without_dask(*args):
    """The CLI in a Python where `import distributed` fails, as on an install without the extra."""
    code = ("import sys; sys.modules['distributed'] = None; from cosim.cli import main; "
            f"sys.exit(main({list(args)!r}))")
    return run_cli(sys.executable, "-c", code, cwd=ROOT)


def test_without_the_extra_cluster_is_an_error_and_jobs_use_the_local_pool(tmp_path):
    out = tmp_path / "study"
    proc = without_dask("study", str(SCENE), "--out", str(out), "--vary", "coupling.window=1e-2",
                        "--cluster", "tcp://127.0.0.1:8786")
    assert proc.returncode == 2
    assert proc.stderr.strip() == ("error: --cluster needs dask.distributed, which is not installed: "
                                   "pip install 'dem-fem-cosim[cluster]'")
    assert not out.exists()
    proc = without_dask("study", str(SCENE), *SHORT, "--out", str(out), "--quiet", "--jobs", "2",
                        "--vary", "coupling.window=1e-2,5e-3")
    assert proc.returncode == 0, proc.stderr
    assert "2 at once in a local pool" in proc.stderr
    workers = {r["worker"] for r in read_rows(out / "study.csv")}
    assert workers == {f"{socket.gethostname()}/local_0", f"{socket.gethostname()}/local_1"}


def test_a_run_over_its_time_limit_is_stopped_and_reported(tmp_path):
    out = tmp_path / "study"
    proc = run_cli("cosim", "study", str(SCENE), "--out", str(out), "--vary", "coupling.window=5e-3",
                   "--timeout", "0.5")
    assert proc.returncode == 2
    assert "the reference run v01 [window=5e-3] failed: stopped after the time limit of 0.5 s" in proc.stderr
    assert not (out / "v01" / "summary.json").exists()


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_scheduler_that_goes_away_is_one_line_and_the_finished_variants_are_kept(tmp_path):
    """A user's `dask scheduler` with one worker (the variants one after another), killed once the first
    variant has its summary: the study says so last, in a line, and its table keeps the finished run."""
    address = f"tcp://127.0.0.1:{free_port()}"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "stdin": subprocess.DEVNULL}
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", address.rsplit(":", 1)[1], "--no-dashboard"], **quiet)
    worker = None
    try:
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                                   "--no-dashboard"], **quiet)
        client = distributed.Client(address, timeout=30, set_as_default=False)
        client.wait_for_workers(1, timeout=60)
        client.close()
        out = tmp_path / "study"
        study = subprocess.Popen(["cosim", "study", str(SCENE), *SHORT, "--out", str(out), "--cluster", address,
                                  "--vary", "coupling.window=1e-2,5e-3,2.5e-3"], stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True)
        deadline = time.monotonic() + 300
        while not (out / "v01" / "summary.json").exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        scheduler.kill()
        _, stderr = study.communicate(timeout=120)
    finally:
        for proc in (scheduler, worker):
            if proc is not None and proc.poll() is None:
                proc.kill()
    assert study.returncode == 5, stderr
    lines = stderr.strip().splitlines()
    assert lines[-1] == (f"error: the Dask scheduler at {address} went away: 1 of 3 runs had ended, their results "
                         "are kept; 2 not run")
    rows = {r["variant"]: r for r in read_rows(out / "study.csv")}
    assert rows["v01"]["failed"] == "" and float(rows["v01"]["wall_time_s"]) > 0
    assert rows["v02"]["failed"] == rows["v03"]["failed"] == f"not run: the Dask scheduler at {address} went away"
