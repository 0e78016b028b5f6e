"""A pluggable kind (contact laws; the master's accelerators, convergence measures, coupling schemes, mappings):
each variant is a module that declares its NAME and DOC; its package lists it once, and the scene's choices,
their documentation and the factory all come from that list."""
from __future__ import annotations

from types import ModuleType
from typing import Literal


class Registry:
    def __init__(self, kind: str, modules: tuple[ModuleType, ...]):
        self.kind = kind
        self.modules = modules

    def __iter__(self):
        return iter(self.modules)

    def __len__(self) -> int:
        return len(self.modules)

    def names(self) -> tuple[str, ...]:
        return tuple(m.NAME for m in self.modules)

    def __getitem__(self, name: str) -> ModuleType:
        for m in self.modules:
            if m.NAME == name:
                return m
        raise KeyError(f"no {self.kind} '{name}'")

    def choice(self):
        """The scene field's type: one of the registered names."""
        return Literal[self.names()]

    def doc(self) -> str:
        return "; ".join(f"{m.NAME}: {m.DOC}" for m in self.modules)
