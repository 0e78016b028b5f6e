"""The scene sections the solvers build from (`[dem]`, `[fem]`), typed dataclasses parsed once from TOML and
checked there; checks that need a solver's knowledge (the critical step, reading a mesh) are the master's
pre-flight (`cosim.scene.inputs`)."""
from .core import SceneError, build, spec, to_dict
from .dem import ContactSpec, DemSpec, SphereSpec, WallSpec
from .fem import BlockMeshSpec, FemSpec, MaterialSpec, MeshSpec

__all__ = ["SceneError", "build", "spec", "to_dict", "ContactSpec", "DemSpec", "SphereSpec", "WallSpec",
           "BlockMeshSpec", "FemSpec", "MaterialSpec", "MeshSpec"]
