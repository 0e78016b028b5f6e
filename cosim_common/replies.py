"""The solvers' replies, each declared once: the server builds one and sends it, the master's client reads it back
typed. A field a server forgets or a master asks for that no server sends is a ProtocolError naming it, at the
first message, not a KeyError deep in a scheme."""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from .protocol import Message, ProtocolError


@dataclass(kw_only=True)
class Reply:
    # the numpy frames of the reply (declared by each command's server, not here: contacts come and go by scene)
    arrays: dict[str, np.ndarray] = field(default_factory=dict, repr=False, compare=False)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.arrays[name]

    def message(self) -> Message:
        return Message("ok", {f.name: getattr(self, f.name) for f in fields(self) if f.name != "arrays"},
                       self.arrays)

    @classmethod
    def read(cls, msg: Message):
        names = [f.name for f in fields(cls) if f.name != "arrays"]
        missing = [name for name in names if name not in msg.fields]
        if missing:
            raise ProtocolError(f"{cls.__name__} reply lacks field {', '.join(map(repr, missing))}")
        return cls(arrays=msg.arrays, **{name: msg.fields[name] for name in names})


# ------------------------------------------------------------------ the DEM solver's
@dataclass(kw_only=True)
class DemKernels(Reply):
    """Whether a scene's kernels are in the cache, and roughly how long compiling them takes (None: unknown)."""
    variant: str
    compiled: bool
    estimate_s: float | None


@dataclass(kw_only=True)
class DemCompiled(Reply):
    seconds: float


@dataclass(kw_only=True)
class DemStarted(Reply):
    """The DEM set up (arrays: facet_vertices, facet_triangles as the DEM holds them)."""
    dt: float
    critical_dt: float
    steps_per_window: int
    particles: int
    facets: int
    facets_total: int
    total_mass: float
    friction: bool
    effects: dict[str, bool]
    threading: dict[str, Any]


@dataclass(kw_only=True)
class DemWindow(Reply):
    """A window advanced (arrays: vertex_force_mean, vertex_force_last, the coupling's contacts, the tangent).
    `history` is the DEM's columns of the history row and `summaries` each effect's summary under its name, so a
    new effect of the DEM reaches history.csv and summary.json without a line of the master's."""
    time: float
    fe_motion_time: float   # where the FE body's rigid motion is: the time less what its drive has been held
    steps: int
    particles: int
    total_mass: float
    max_penetration: float
    wall_force: list[float]
    tool_force: list[float] | None
    stopped: bool
    stop_reason: str
    guard_trip: str       # the stability guard's finding, the window undone ("": none)
    tangential_history_rows: int
    state_mb: float
    memory_peak_mb: float
    history: dict[str, float]
    summaries: dict[str, Any]


@dataclass(kw_only=True)
class DemOutputs(Reply):
    """The files an output wrote (arrays: fe_vertex_wear_depth with wear and FE facets)."""
    files: list[str]
    csv_files: list[str]


@dataclass(kw_only=True)
class DemClock(Reply):
    """Where the DEM is after a checkpoint or a restore."""
    time: float
    steps: int


# ------------------------------------------------------------------ the FE solver's
@dataclass(kw_only=True)
class FemStarted(Reply):
    """The FE body set up (arrays: interface_nodes, interface_coords, interface_triangles, interface_normals)."""
    nodes: int
    dofs: int
    setup_time_s: float
    solver: str
    solver_threads: int | None


@dataclass(kw_only=True)
class FemSolved(Reply):
    """One load case or time step solved (arrays: interface_displacement)."""
    reaction_total: list[float]


@dataclass(kw_only=True)
class FemResponse(Reply):
    """The interface's answer to a stack of loads (arrays: interface_displacements)."""


@dataclass(kw_only=True)
class FemResults(Reply):
    """What the FE body reports for the summary."""
    results: dict[str, Any]


@dataclass(kw_only=True)
class FemOutputs(Reply):
    files: list[str]


@dataclass(kw_only=True)
class Done(Reply):
    """A command that answers nothing but that it is done."""
