"""One-way: the DEM runs with rigid facets; at the exchange instants its forces load the FE body."""


def run(coupling) -> None:
    every = coupling.scene.coupling.exchange_every
    total = coupling.scene.n_windows
    for w in range(1, total + 1):
        reply = coupling.advance_dem()
        if coupling.has_fem and ((every and w % every == 0) or w == total or reply.fields.get("stopped")):
            coupling.exchange(reply["vertex_force_last"])
        coupling.end_window(reply)
        if coupling.stopped:
            break
