"""Where a coupled run stands: the windows done, the clock, the counts and events that go into the summary. Its
fields are exactly what a checkpoint keeps of the master and what a resumed run reads back."""
from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields


@dataclass
class RunRecord:
    windows_done: int = 0
    time: float = 0.0                     # the simulated time at the end of the last window done
    exchanges: int = 0                    # FE solves of the interface load
    displacement_messages: int = 0        # DEM windows run with the FE facets' displacement
    iterations_total: int = 0
    max_iterations_in_window: int = 0
    unconverged_windows: list[int] = field(default_factory=list)
    window_halvings: int = 0
    windows_at_floor: int = 0             # windows accepted at their map's noise floor (converged_at_floor)
    noise_floor_max: float = 0.0          # the largest floor (m) of those
    interface_residual: float | None = None
    events: dict = field(default_factory=lambda: {"peak_facet_force": 0.0})
    # the wall-clock time the master waited for each solver's work (DEM windows; FE set-up, solves, results)
    solver_seconds: dict = field(default_factory=lambda: {"dem": 0.0, "fem": 0.0})

    def state(self) -> dict:
        return asdict(self)

    def restore(self, state: dict) -> None:
        """Back to a checkpoint's state, in place: the solver clients keep counting into this record."""
        for f in fields(self):
            setattr(self, f.name, state[f.name])
