"""Constant under-relaxation: x_next = x + omega (x~ - x)."""
import numpy as np


class ConstantRelaxation:
    def __init__(self, spec):
        self.omega = spec.omega

    def start_window(self) -> None:
        pass

    def update(self, x: np.ndarray, x_tilde: np.ndarray) -> np.ndarray:
        return x + self.omega * (x_tilde - x)

    def end_window(self) -> None:
        pass

    @property
    def relaxation(self) -> float:
        return self.omega

    def state(self) -> dict:
        return {}

    def load_state(self, state: dict) -> None:
        pass
