"""The master's face of each solver process: one method a command, the reply typed as the server declared it
(`cosim_common.replies`), the time the master waits for the solver's work counted in the run record."""
from __future__ import annotations

import time

import numpy as np

from cosim_common import replies
from cosim_common.transport import MasterTransport

from .run_record import RunRecord

# The FE set-up (SuperLU's factorization above all) holds the GIL for up to minutes on a large mesh, and with
# it the heartbeat thread: its silence then is not a hang. A killed FE process is still noticed at once.
FEM_SETUP_PATIENCE_S = 900.0


class SolverClient:
    role = ""

    def __init__(self, transport: MasterTransport, record: RunRecord):
        self.transport = transport
        self.record = record

    def _ask(self, command: str, reply: type[replies.Reply], fields: dict | None = None,
             arrays: dict | None = None, counted: bool = False, patience: float | None = None):
        started = time.perf_counter()
        message = self.transport.request(self.role, command, fields, arrays, patience=patience)
        if counted:
            self.record.solver_seconds[self.role] += time.perf_counter() - started
        return reply.read(message)

    def checkpoint(self, path: str) -> None:
        self._ask("checkpoint", replies.Done, {"path": path})

    def restore(self, path: str) -> None:
        self._ask("restore", replies.Done, {"path": path})


class DemClient(SolverClient):
    role = "dem"

    def kernels(self, dem: dict) -> replies.DemKernels:
        return self._ask("kernels", replies.DemKernels, {"dem": dem})

    def start_compiling(self, dem: dict, fe_body: bool) -> int:
        """Sends the compile command and returns at once: the FE body is set up meanwhile."""
        return self.transport.send(self.role, "compile", {"dem": dem, "fe_body": fe_body})

    def compiled(self, request: int) -> float:
        """The seconds the compile of `start_compiling` took, once it is done."""
        return replies.DemCompiled.read(self.transport.wait(self.role, request)).seconds

    def init(self, dem: dict, window: float, fields: dict, arrays: dict) -> replies.DemStarted:
        return self._ask("init", replies.DemStarted, {"dem": dem, "window": window, **fields}, arrays)

    def advance(self, window_index: int, u_end: np.ndarray | None, tangent: str | None,
                steps: int | None, jitter: tuple[float, str] | None = None) -> replies.DemWindow:
        """jitter: (eps, load): the reply also carries force_jitter, the load's departure from a smooth function
        of u_end at the scale eps (DemSolver.jitter)."""
        fields = ({"window": window_index} | ({"tangent": tangent} if tangent else {})
                  | ({"steps": steps} if steps is not None else {})
                  | ({"jitter": jitter[0], "jitter_load": jitter[1]} if jitter else {}))
        return self._ask("advance", replies.DemWindow, fields, {} if u_end is None else {"u_end": u_end},
                         counted=True)

    def keep_window_start(self, window_index: int) -> None:
        """The DEM keeps its state in memory, to be restored when an iteration runs the window again."""
        self._ask("checkpoint", replies.DemClock, {"window": window_index})

    def back_to_window_start(self, window_index: int) -> None:
        self._ask("restore", replies.DemClock, {"window": window_index})

    def output(self, path: str) -> replies.DemOutputs:
        return self._ask("output", replies.DemOutputs, {"path": path})


class FemClient(SolverClient):
    role = "fem"

    def init(self, fem: dict, window: float) -> replies.FemStarted:
        return self._ask("init", replies.FemStarted, {"fem": fem, "window": window}, counted=True,
                         patience=FEM_SETUP_PATIENCE_S)

    def solve(self, window_index: int, time_at: float, interface_force: np.ndarray) -> replies.FemSolved:
        """The FE body under the interface force (in its own axes; its frame's loads taken at `time_at`)."""
        return self._ask("solve", replies.FemSolved, {"window": window_index, "time": time_at},
                         {"interface_force": interface_force}, counted=True)

    def respond(self, window_index: int, interface_forces: np.ndarray) -> np.ndarray:
        """The interface displacements answering each of a stack of loads (the body's state untouched)."""
        return self._ask("respond", replies.FemResponse, {"window": window_index},
                         {"interface_forces": interface_forces}, counted=True)["interface_displacements"]

    def results(self) -> dict:
        return self._ask("results", replies.FemResults, counted=True).results

    def output(self, path: str, time_at: float, arrays: dict) -> replies.FemOutputs:
        return self._ask("output", replies.FemOutputs, {"path": path, "time": time_at}, arrays)
