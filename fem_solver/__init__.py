"""The finite element solver: a server process that answers the coupling master's commands."""
from cosim.threads import limit_openmp_spinning

limit_openmp_spinning()
