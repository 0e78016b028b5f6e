"""`dem-solver --connect ENDPOINT`: a DEM solver process serving a coupling master."""
from __future__ import annotations

import sys

from cosim_common.solver_cli import serve


def _server(endpoint, threads):
    from cosim_common.threads import start_numba_threads

    from .server import DemServer
    # numba's thread count belongs to the thread that sets it: the work thread that runs every command
    threading = endpoint.worker.call(start_numba_threads, threads)
    print(f"dem-solver: numba threading layer {threading['layer']}, {threading['threads']} threads",
          file=sys.stderr, flush=True)
    return DemServer(threading)


def main(argv: list[str] | None = None) -> int:
    return serve("dem", sys.argv[1:] if argv is None else argv, __doc__,
                 "threads of the DEM's parallel kernels (numba)", _server)


if __name__ == "__main__":
    sys.exit(main())
