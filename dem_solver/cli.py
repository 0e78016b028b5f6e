"""`dem-solver --connect ENDPOINT`: a DEM solver process serving a coupling master."""
from __future__ import annotations

import argparse
import sys


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="dem-solver", description=__doc__)
    parser.add_argument("--connect", required=True, help="the master's endpoint, e.g. tcp://127.0.0.1:5555")
    parser.add_argument("--threads", type=int, default=None, help="threads of the DEM's parallel kernels (numba)")
    parser.add_argument("--timeout", type=float, default=30.0, help="exit when the master is silent this long, s")
    parser.add_argument("--curve-keys", metavar="DIR", help="CURVE keys (DIR/solver.key_secret and the master's "
                        "DIR/master.key, from `cosim keys DIR`) for a master started with --curve-keys")
    parser.add_argument("--die-with-parent", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    from cosim.threads import start_numba_threads
    from cosim.transport import EndpointError, SolverEndpoint, die_with_parent
    if args.die_with_parent:
        die_with_parent()
    try:
        endpoint = SolverEndpoint(args.connect, "dem", args.timeout, args.curve_keys)
    except EndpointError as exc:
        print(f"dem-solver: {exc}", file=sys.stderr)
        return 2
    threading = endpoint.worker.call(start_numba_threads, args.threads)
    print(f"dem-solver: numba threading layer {threading['layer']}, {threading['threads']} threads",
          file=sys.stderr, flush=True)
    from .server import DemServer
    return endpoint.serve(DemServer(threading).handlers())


if __name__ == "__main__":
    sys.exit(main())
