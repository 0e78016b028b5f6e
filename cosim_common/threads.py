"""Thread settings of the solver processes: OpenMP spinning, numba's thread pool, the BLAS threads."""
import os

# libgomp's idle threads spin about 300k iterations (a few ms) before they sleep. On a machine with more
# runnable threads than cores (a coupled run on a laptop, a shared node) the spinning steals the cores from the
# threads doing the work: measured on 2 cores at load 11, the DEM's 2-thread step ran 0.11 M particle-steps/s
# with the default, 5.3 M/s with 2000. On a machine with idle cores the opposite holds: a DEM step opens a
# parallel region every 0.1-1 ms, and a thread that went to sleep in between is woken through the hypervisor on
# a virtual machine (8k bed, 2 threads on 2 idle cores: 1.2-1.5x one thread with 2000, 1.5-1.7x with the
# default). So the short spin only where the machine is busy when the solver starts.
SPIN_COUNT_BUSY = "2000"
BLAS_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def limit_openmp_spinning() -> None:
    """Before the first parallel kernel runs (libgomp reads it once); a user's own setting wins."""
    if os.getloadavg()[0] > physical_cores() - 1:
        os.environ.setdefault("GOMP_SPINCOUNT", SPIN_COUNT_BUSY)


def physical_cores() -> int:
    """Cores this process may run on, a core's hardware threads counted once (two threads of one core share
    its floating-point units, which the DEM's kernels keep busy)."""
    cores = set()
    for cpu in os.sched_getaffinity(0):
        try:
            with open(f"/sys/devices/system/cpu/cpu{cpu}/topology/thread_siblings_list") as f:
                cores.add(f.read().strip())
        except OSError:
            cores.add(str(cpu))
    return max(1, len(cores))


def default_threads(concurrent_runs: int = 1) -> int:
    """The DEM's threads where neither --threads nor dem.threads says: the physical cores, shared among the
    runs that go at once (a study's --jobs). The FE solve and the master do not count against them: the
    coupling schemes are staggered, so the FE solves while the DEM waits, and the master waits on both."""
    return max(1, physical_cores() // max(1, concurrent_runs))


# numba's own order is tbb, omp, workqueue. Launching a parallel region costs ~4 us with omp, 30-260 us with
# TBB and ~55 us with workqueue (2 cores; TBB's cost grows with the machine's load), three regions a DEM step.
LAYER_PRIORITY = "omp tbb workqueue"


def prefer_fast_threading_layer() -> None:
    """Before numba is imported: omp first where the user chose no layer nor an order of their own."""
    if "NUMBA_THREADING_LAYER" not in os.environ and "NUMBA_THREADING_LAYER_PRIORITY" not in os.environ:
        os.environ["NUMBA_THREADING_LAYER_PRIORITY"] = LAYER_PRIORITY


def limit_blas_threads(threads: int) -> None:
    """Before numpy or a solver library is loaded (they read these once)."""
    for name in BLAS_THREAD_VARIABLES:
        os.environ[name] = str(threads)


def start_numba_threads(threads: int | None) -> dict:
    """On the thread that will run every kernel (numba's thread count belongs to the thread that sets it):
    sets the count, starts numba's thread pool, and says which threading layer it took and how many threads
    are in use. A user's NUMBA_THREADING_LAYER is numba's own choice and stays so."""
    import numba
    if threads:
        numba.set_num_threads(threads)
    count = numba.get_num_threads()  # starts the pool, which picks the layer
    return {"layer": numba.threading_layer(), "threads": int(count)}
