"""`fem-solver --connect ENDPOINT`: an FEM solver process serving a coupling master."""
from __future__ import annotations

import argparse
import sys


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="fem-solver", description=__doc__)
    parser.add_argument("--connect", required=True, help="the master's endpoint, e.g. tcp://127.0.0.1:5555")
    parser.add_argument("--threads", type=int, default=None, help="numba threads")
    parser.add_argument("--timeout", type=float, default=30.0, help="exit when the master is silent this long, s")
    parser.add_argument("--die-with-parent", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    from cosim.transport import SolverEndpoint, die_with_parent
    if args.die_with_parent:
        die_with_parent()
    from .server import FemServer
    return SolverEndpoint(args.connect, "fem", args.timeout).serve(FemServer().handlers())


if __name__ == "__main__":
    sys.exit(main())
