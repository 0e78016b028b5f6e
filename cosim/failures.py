"""The ways a run ends early that are the scene's, not a solver's fault (each its own exit code in cli.py)."""


class GuardTripped(RuntimeError):
    """The DEM's stability guard found the run blown up (dem_solver/guard.py): the message says what, where and
    what to change; the last good window is written with a checkpoint to resume from."""
