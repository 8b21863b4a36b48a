"""Type stubs of the package gridmap (see gridmap/_gridmap.pyi)."""

from __future__ import annotations

from typing import Any, Callable, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

from ._gridmap import (
    CERTAINTY_NAMES as CERTAINTY_NAMES,
    CLASS_NAMES as CLASS_NAMES,
    Controller as Controller,
    Duration as Duration,
    Field as Field,
    InteriorResult as InteriorResult,
    Length as Length,
    Lengths as Lengths,
    MapResult as MapResult,
    Numbers as Numbers,
    Range as Range,
    SteerResult as SteerResult,
    TrajectoryResult as TrajectoryResult,
    Viscosity as Viscosity,
    __version__ as __version__,
    steer as steer,
    trajectory as trajectory,
)

ProgressArg = Union[None, bool, Callable[[int, int], Any]]

def map(modes: Union[int, Sequence[int]] = 5, spacing: Length = 5.0, height: Length = 800.0,
        radii: Optional[Lengths] = None, hull: str = "strict", field: Optional[Field] = None,
        backend: str = "auto", adapter: Optional[str] = None, classes: bool = True,
        fold: bool = True, contrast: Optional[Numbers] = None, energy: Optional[Numbers] = None,
        viscosity: Optional[Viscosity] = None, progress: ProgressArg = None) -> MapResult: ...
def modes_table(to: int = 20, start: int = 1, spacing: Length = 5.0, height: Length = 800.0,
                hull: str = "strict", target: float = 80.0, field: Optional[Field] = None,
                fold: bool = True, progress: ProgressArg = None) -> list[dict[str, Any]]: ...
def sweep(particles: Range = (2, 10), modes: Range = (2, 20), samples: int = 3000,
          positions: str = "continuous", seed: int = 1, hull: str = "strict",
          spacing: Length = 5.0, height: Length = 800.0, field: Optional[Field] = None,
          backend: str = "auto", adapter: Optional[str] = None, direct: bool = False,
          progress: ProgressArg = None) -> list[dict[str, Any]]: ...
def interior(vectors: npt.ArrayLike, margin: str = "verdict",
             certify: bool = True) -> InteriorResult: ...
