"""The command line both solver processes share: `--connect ENDPOINT [--threads T] [--timeout S] [--curve-keys
DIR]`, the endpoint to the master, and the process's quick exit."""
from __future__ import annotations

import argparse
import os
import sys
from typing import Callable


def serve(role: str, argv: list[str], description: str, threads_help: str,
          server_for: Callable, limit_threads: Callable[[int | None], None] | None = None) -> int:
    """Parses the solver's arguments, connects to the master and answers its commands until it says stop.

    `limit_threads(threads)` runs before the transport (and numpy with it) is loaded, for settings a library
    reads once at its import; `server_for(endpoint, threads)` makes the server whose handlers answer.
    """
    parser = argparse.ArgumentParser(prog=f"{role}-solver", description=description)
    parser.add_argument("--connect", required=True, help="the master's endpoint, e.g. tcp://127.0.0.1:5555")
    parser.add_argument("--threads", type=int, default=None, help=threads_help)
    parser.add_argument("--timeout", type=float, default=30.0, help="exit when the master is silent this long, s")
    parser.add_argument("--curve-keys", metavar="DIR", help="CURVE keys (DIR/solver.key_secret and the master's "
                        "DIR/master.key, from `cosim keys DIR`) for a master started with --curve-keys")
    parser.add_argument("--die-with-parent", type=int, metavar="PID", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if limit_threads is not None:
        limit_threads(args.threads)
    from .transport import EndpointError, SolverEndpoint, die_with_parent
    if args.die_with_parent and not die_with_parent(args.die_with_parent):
        return 3
    try:
        endpoint = SolverEndpoint(args.connect, role, args.timeout, args.curve_keys)
    except EndpointError as exc:
        print(f"{role}-solver: {exc}", file=sys.stderr)
        return 2
    return endpoint.serve(server_for(endpoint, args.threads).handlers())


def exit_now(code: int) -> None:
    """Ends the process once its work is done and written, without the interpreter's teardown (unloading
    numba, scipy and their threads takes ~0.4 s, on every run, for nothing)."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
