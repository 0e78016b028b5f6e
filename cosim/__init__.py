"""DEM-FEM co-simulation: the coupling master, its transport, mapping and schemes, and the Python API.

    import cosim
    scene = cosim.Scene.load("configs/press.toml").set("dem.contact.friction_angle", 0.4)
    result = cosim.run(scene)
    result.summary["fem"]["max_von_mises"], result.history["facet_force_z"], result.fe_body()

The API's names load on first use: a solver's plug-in that imports a module of this package does not pay for
them."""

_EXPORTS = {"Scene": "api", "run": "api", "compare": "api", "study": "api", "Table": "api", "Result": "result",
            "SceneError": "errors", "SolverFault": "errors", "CouplingDiverged": "errors",
            "GuardTripped": "errors", "MappingError": "errors", "EndpointError": "errors",
            "MissingExtra": "errors", "RenderError": "errors"}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'cosim' has no attribute {name!r}")
    from importlib import import_module
    return getattr(import_module(f".{_EXPORTS[name]}", __name__), name)


def __dir__():
    return sorted(list(globals()) + list(_EXPORTS))
