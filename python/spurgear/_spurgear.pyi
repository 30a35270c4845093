"""Type stubs of the compiled extension (the Rust side of spurgear)."""

from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

POLL_SECONDS: float

class InputError(ValueError):
    field: str

class SolverError(RuntimeError): ...
class ConvergenceError(SolverError): ...

class SpurPair:
    eps: float
    mu: float
    f0: float
    backlash: float
    ste: np.ndarray
    equivalent_mass: Optional[float]
    natural_frequency: Optional[float]
    def __init__(self, eps: float = 0.05, mu: float = 0.2, f0: float = 0.9,
                 ste: Sequence[float] = ..., backlash: float = 1.0) -> None: ...
    @staticmethod
    def from_physical(*, inertia_a: float, inertia_b: float, radius_a: float, radius_b: float,
                      mesh_stiffness: float, stiffness_variation: float, damping: float, torque_a: float,
                      backlash: float, ste: Sequence[float] = ...) -> "SpurPair": ...
    def with_param(self, name: str, value: float) -> "SpurPair": ...
    def to_general(self) -> "GeneralModel": ...

class Element:
    name: str
    direction: np.ndarray
    stiffness: float
    gap: float
    damping: float
    def __init__(self, name: str, direction: Sequence[float], stiffness: float, gap: float,
                 damping: float = 0.0, stiffness_harmonics: Sequence[Sequence[float]] = ...,
                 ste: Sequence[Tuple[int, float, float]] = ...) -> None: ...

class Forcing:
    harmonic: int
    def __init__(self, harmonic: int, cos: Sequence[float] = ..., sin: Sequence[float] = ...,
                 omega2_cos: Sequence[float] = ..., omega2_sin: Sequence[float] = ...) -> None: ...

class GeneralModel:
    dof: int
    kind: str
    mapping: List[str]
    element_names: List[str]
    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    load: np.ndarray
    elements: List[Element]
    def __init__(self, mass: Any, load: Any, damping: Any = None, stiffness: Any = None,
                 elements: Sequence[Element] = ..., forcing: Sequence[Forcing] = ...) -> None: ...
    def get(self, name: str) -> float: ...
    def with_param(self, name: str, value: float) -> "GeneralModel": ...
    def to_json(self) -> str: ...

def Idler(*, inertia: Sequence[float], base_radius: Sequence[float], mesh_stiffness: Sequence[float],
          stiffness_variation: Sequence[float], mesh_damping: Sequence[float], input_torque: float,
          backlash: Sequence[float], mesh_phase: float = 0.0, output_torque: Optional[float] = None,
          ste: Tuple[Sequence[Tuple[int, float, float]], Sequence[Tuple[int, float, float]]] = ...) -> GeneralModel: ...
def GearedRotor(*, mass: Sequence[float], inertia: Sequence[float], base_radius: Sequence[float],
                bearing_stiffness: Sequence[float], bearing_damping: Sequence[float],
                bearing_clearance: Sequence[float], mesh_stiffness: float, stiffness_variation: float,
                mesh_damping: float, backlash: float, torque: Sequence[float],
                ste: Sequence[Tuple[int, float, float]] = ...) -> GeneralModel: ...

def solve_raw(model: Any, omega: float, harmonics: int = 11, nu: int = 1,
              guess: Optional[List[float]] = None) -> Dict[str, Any]: ...
def trace_raw(model: Any, parameter: str, omega: float, from_: float, to: float, harmonics: int = 11,
              nu: int = 1, guess: Optional[List[float]] = None,
              monitor_threads: Optional[int] = None, max_step: Optional[float] = None) -> Dict[str, Any]: ...
def simulate_raw(model: Any, omega: float, periods: int = 200, samples_per_period: int = 64,
                 rtol: float = 1e-10, atol: float = 1e-12, y0: Optional[List[float]] = None) -> Dict[str, Any]: ...
def steady_state_raw(model: Any, omega: float, periods: int = 2000, rtol: float = 1e-10, atol: float = 1e-12,
                     y0: Optional[List[float]] = None) -> Dict[str, Any]: ...
def shoot_raw(model: Any, omega: float, nu: int = 1, y0: Optional[List[float]] = None, harmonics: int = 32,
              rtol: float = 1e-12, atol: float = 1e-13) -> Dict[str, Any]: ...
def load_config_raw(path: str) -> Dict[str, Any]: ...
def run_config_raw(path: str, out: str, quiet: bool = True, resume: bool = False) -> bool: ...
def check_run_config_raw(path: str, out: str) -> None: ...
def map_raw(model: Any, parameter: str, from_: float, to: float, rows: int, omega_from: float, omega_to: float,
            columns: int, harmonics: int = 11, nu: int = 1,
            amplitude_limit: Optional[float] = None, max_step: Optional[float] = None) -> Dict[str, Any]: ...
def sweep_raw(model: Any, omega_from: float, omega_to: float, points: int,
              direction: str = "both") -> Dict[str, Any]: ...
def _active_jobs() -> int: ...
