"""Thread settings every solver process applies before numba starts its OpenMP threads."""
import os

# libgomp's idle threads spin about 300k iterations before they sleep. On a machine with more runnable
# threads than cores (a coupled run on a laptop, a shared node) the spinning steals the cores from the
# threads doing the work: measured on 2 cores at load 11, the DEM's 2-thread step ran 0.11 M particle-steps/s
# with the default, 5.3 M/s with 2000. On an idle machine the short spin costs nothing measurable.
SPIN_COUNT = "2000"


def limit_openmp_spinning() -> None:
    """Before the first parallel kernel runs (libgomp reads it once); a user's own setting wins."""
    os.environ.setdefault("GOMP_SPINCOUNT", SPIN_COUNT)
