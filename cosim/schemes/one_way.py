"""One-way: the DEM runs with rigid facets; at the exchange instants its forces load the FE body."""


NAME = "one-way"
DOC = "rigid facets, forces sent to the FEM at the exchange instants"


class Scheme:
    def __init__(self, coupling):
        self.coupling = coupling

    def run(self) -> None:
        c = self.coupling
        every = c.scene.coupling.exchange_every
        total = c.scene.n_windows
        while c.record.windows_done < total and not c.stopped:
            reply = c.advance_dem()
            w = c.record.windows_done + 1
            if c.has_fem and ((every and w % every == 0) or w == total or reply.stopped):
                c.exchange(reply["vertex_force_last"])
            c.end_window(reply, self)
            if c.stopped:
                break

    def state(self) -> dict:
        return {}

    def load_state(self, state: dict) -> None:
        pass
