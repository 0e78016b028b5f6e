"""The finite element solver: a server process that answers the coupling master's commands."""
from cosim_common.kernel_cache import use_cache_per_source
from cosim_common.threads import limit_openmp_spinning, prefer_fast_threading_layer

use_cache_per_source()
limit_openmp_spinning()
prefer_fast_threading_layer()
