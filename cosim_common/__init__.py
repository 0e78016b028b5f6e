"""The ground floor every process stands on, importing nothing else of ours: the scene sections the solvers build
from, the wire protocol, the transport, checkpoints, mesh files and the solvers' runtime settings (kernel cache,
threads, the command line they share). The solvers import only it; the coupling master (`cosim`) imports it and
the solvers."""
