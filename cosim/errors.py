"""Every way a run, a check, a comparison or a study stops with a message for the user, in one place: the API
raises them, the CLI prints their one-line message and exits with the code of each (cosim/cli.py)."""
from cosim_common.scene import SceneError
from cosim_common.transport import EndpointError, SolverFault

from .failures import GuardTripped
from .mapping import MappingError
from .schemes.two_way_implicit import CouplingDiverged

__all__ = ["SceneError", "EndpointError", "SolverFault", "GuardTripped", "MappingError", "CouplingDiverged",
           "MissingExtra", "RenderError"]


class MissingExtra(ImportError):
    """An optional part that needs a package not installed; the message names the extra that installs it."""

    def __init__(self, what: str, package: str, extra: str):
        super().__init__(f"{what} needs {package}, which is not installed: pip install 'dem-fem-cosim[{extra}]'")



class RenderError(RuntimeError):
    """VTK could not draw here (its drawing process died); the message says what it needs."""
