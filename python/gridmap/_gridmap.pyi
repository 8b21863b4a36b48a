"""Type stubs of the native module gridmap._gridmap (PyO3)."""

from __future__ import annotations

from os import PathLike
from typing import Any, Callable, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

Length = Union[float, str]
"""A length: micrometres as a number, or a string with its unit ("5um", "0.8mm")."""
Duration = Union[float, str]
"""A duration: seconds as a number, or a string with its unit ("0.2s", "20ms")."""
Viscosity = Union[float, str]
"""A dynamic viscosity: Pa s as a number, or a string with its unit ("0.89mPa.s", "1cP")."""
Range = Union[int, Tuple[int, int], str]
Numbers = Union[float, Sequence[float]]
Lengths = Union[Sequence[Length], str]
Progress = Optional[Callable[[int, int], Any]]

CLASS_NAMES: Sequence[str]
CERTAINTY_NAMES: Sequence[str]
__version__: str

class Field:
    """A mode field from data: per mode, the reference particle's velocity at sample positions."""
    @staticmethod
    def read(path: Union[str, PathLike[str]], units: str = "", radius: Optional[Length] = None,
             viscosity: Optional[Viscosity] = None, outside: str = "refuse") -> Field: ...
    @staticmethod
    def from_arrays(x_um: npt.ArrayLike, values: npt.ArrayLike, quantity: str = "velocity",
                    std: Optional[npt.ArrayLike] = None, unit: Optional[str] = None,
                    labels: Optional[Sequence[str]] = None, step: Optional[Duration] = None,
                    radius: Optional[Length] = None, viscosity: Optional[Viscosity] = None,
                    outside: str = "refuse", name: str = "arrays") -> Field: ...
    @property
    def modes(self) -> int: ...
    @property
    def labels(self) -> list[str]: ...
    @property
    def quantity(self) -> str: ...
    @property
    def source(self) -> str: ...
    @property
    def reference_radius_um(self) -> float: ...
    def x_um(self, mode: int) -> npt.NDArray[np.float64]: ...
    def velocity_um_s(self, mode: int) -> npt.NDArray[np.float64]: ...
    def velocity(self, mode: int, x_um: Sequence[float]) -> npt.NDArray[np.float64]: ...
    def report(self, modes: Optional[int] = None) -> dict[str, Any]: ...

class MapResult:
    classes: Optional[npt.NDArray[np.uint8]]
    counts: dict[str, int]
    percent: float
    percent_strict: float
    percent_closed: float
    controllable: int
    hull: str
    x_um: npt.NDArray[np.float64]
    summary: dict[str, Any]
    note: Optional[str]
    elapsed_ms: float

class InteriorResult:
    codes: npt.NDArray[np.uint8]
    margins: npt.NDArray[np.float64]
    margin_is_bound: npt.NDArray[np.bool_]
    certified: npt.NDArray[np.bool_]
    certainty: npt.NDArray[np.uint8]
    single: bool
    @property
    def interior(self) -> npt.NDArray[np.bool_]: ...
    @property
    def verdicts(self) -> list[str]: ...
    def __len__(self) -> int: ...

class Controller:
    """The closed-loop controller of `gridmap controller`, in-process."""
    def __new__(cls, modes: int = 5, particles: int = 2, field: Optional[Field] = None,
                policy: str = "lp", step: Duration = "auto", height: Length = 800.0,
                radii: Optional[Lengths] = None, contrast: Optional[Numbers] = None,
                energy: Optional[Numbers] = None, viscosity: Optional[Viscosity] = None,
                objective: str = "relaxed") -> Controller: ...
    def decide(self, positions_um: Union[Sequence[float], npt.NDArray[np.float64]],
               targets_um: Union[Sequence[float], npt.NDArray[np.float64]],
               modes: Optional[int] = None, policy: Optional[str] = None) -> dict[str, Any]: ...
    def reset(self) -> None: ...
    @property
    def modes(self) -> list[int]: ...
    @property
    def particles(self) -> int: ...
    @property
    def policy(self) -> str: ...

class SteerResult:
    t_s: npt.NDArray[np.float64]
    x_um: npt.NDArray[np.float64]
    seen_um: npt.NDArray[np.float64]
    weights: npt.NDArray[np.float64]
    report: dict[str, Any]
    schedule: list[Tuple[int, float]]
    reached: bool

class TrajectoryResult:
    t_s: npt.NDArray[np.float64]
    x_um: npt.NDArray[np.float64]
    mode: npt.NDArray[np.uint32]
    report: Any

def map(modes: Union[int, Sequence[int]] = 5, spacing: Length = 5.0, height: Length = 800.0,
        radii: Optional[Lengths] = None, hull: str = "strict", field: Optional[Field] = None,
        backend: str = "auto", adapter: Optional[str] = None, classes: bool = True,
        fold: bool = True, contrast: Optional[Numbers] = None, energy: Optional[Numbers] = None,
        viscosity: Optional[Viscosity] = None, progress: Progress = None) -> MapResult: ...
def modes_table(to: int = 20, start: int = 1, spacing: Length = 5.0, height: Length = 800.0,
                hull: str = "strict", target: float = 80.0, field: Optional[Field] = None,
                fold: bool = True, progress: Progress = None) -> list[dict[str, Any]]: ...
def sweep(particles: Range = (2, 10), modes: Range = (2, 20), samples: int = 3000,
          positions: str = "continuous", seed: int = 1, hull: str = "strict",
          spacing: Length = 5.0, height: Length = 800.0, field: Optional[Field] = None,
          backend: str = "auto", adapter: Optional[str] = None, direct: bool = False,
          progress: Progress = None) -> list[dict[str, Any]]: ...
def interior(vectors: npt.NDArray[np.float64], margin: str = "verdict",
             certify: bool = True) -> InteriorResult: ...
def steer(start_um: Sequence[float], target_um: Sequence[float], modes: int = 5,
          policy: str = "lp", step: Duration = "auto", substep: Duration = "auto",
          mixing: str = "multiplex", tolerance: Length = 5.0, timeout: Duration = 600.0,
          brownian: bool = False, temperature: float = 298.0, tracking_noise: Length = 0.0,
          seed: int = 1, field: Optional[Field] = None, plant_field: Optional[Field] = None,
          height: Length = 800.0, radii: Optional[Lengths] = None,
          contrast: Optional[Numbers] = None, energy: Optional[Numbers] = None,
          viscosity: Optional[Viscosity] = None, objective: str = "relaxed") -> SteerResult: ...
def trajectory(start_um: Sequence[float], schedule: Sequence[Tuple[int, Union[float, str]]],
               samples: int = 400, field: Optional[Field] = None, height: Length = 800.0,
               radii: Optional[Lengths] = None, contrast: Optional[Numbers] = None,
               energy: Optional[Numbers] = None,
               viscosity: Optional[Viscosity] = None) -> TrajectoryResult: ...
def _keyworded(text: str) -> str: ...
def _wording() -> list[Tuple[str, str]]: ...
