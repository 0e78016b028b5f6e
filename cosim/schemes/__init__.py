"""Coupling schemes, chosen by `coupling.mode`: each runs the windows of a scene on a `Coupling`."""
from . import one_way, two_way_explicit, two_way_implicit

SCHEMES = {"one-way": one_way.run, "two-way-explicit": two_way_explicit.run,
           "two-way-implicit": two_way_implicit.run}
