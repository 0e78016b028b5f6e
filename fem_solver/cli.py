"""`fem-solver --connect ENDPOINT`: an FEM solver process serving a coupling master (`fem-solver solve`, one-way
from a force file, is the master's job: `cosim.fem_command`)."""
from __future__ import annotations

import sys

from cosim_common.solver_cli import serve
from cosim_common.threads import limit_blas_threads

THREADS_HELP = "threads of the linear solver (its BLAS and OpenMP); default: the libraries' own"


def _limit(threads):
    if threads:
        limit_blas_threads(threads)


def _server(endpoint, threads):
    from .server import FemServer
    return FemServer(threads)


def serve_main(argv: list[str]) -> int:
    return serve("fem", argv, "an FEM solver process serving a coupling master; or `fem-solver solve SCENE.toml "
                 "--forces FORCES.csv` (see `fem-solver solve --help`)", THREADS_HELP, _server, _limit)


def main(argv: list[str] | None = None) -> int:
    return serve_main(sys.argv[1:] if argv is None else argv)


if __name__ == "__main__":
    sys.exit(main())
