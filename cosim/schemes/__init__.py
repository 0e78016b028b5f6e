"""Coupling schemes, chosen by `coupling.mode`: each runs the windows of a scene on a `Coupling`, from
whatever window the coupling is at (0, or the window of the checkpoint a run resumes from)."""
from .auto import Auto
from .one_way import OneWay
from .two_way_explicit import TwoWayExplicit
from .two_way_implicit import TwoWayImplicit

SCHEMES = {"one-way": OneWay, "two-way-explicit": TwoWayExplicit, "two-way-implicit": TwoWayImplicit,
           "auto": Auto}
