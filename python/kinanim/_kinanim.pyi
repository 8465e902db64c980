"""Type stubs of kinanim's extension module."""

import os
from typing import List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

class InputError(ValueError):
    """Bad input: the message names the file and the place."""

class Trial:
    """A trial: named markers × frames × 3 coordinates in metres at a fixed rate (NaN where missing)."""
    @property
    def path(self) -> str: ...
    @property
    def markers(self) -> List[str]: ...
    @property
    def labels(self) -> List[str]: ...
    @property
    def sample_rate_hz(self) -> float: ...
    @property
    def n_frames(self) -> int: ...
    @property
    def dims(self) -> int: ...
    @property
    def units(self) -> str: ...
    @property
    def frame_numbers(self) -> npt.NDArray[np.int64]: ...
    @property
    def time_s(self) -> npt.NDArray[np.float64]: ...
    @property
    def warnings(self) -> List[str]: ...
    def positions(self, name: str) -> npt.NDArray[np.float64]:
        """A marker's positions, shape (frames, 3), metres."""
    def provenance(self, name: str) -> List[str]:
        """Per sample: 'raw', 'filtered', 'interpolated' or 'missing'."""
    def to_pandas(self): ...

def read(path: Union[str, os.PathLike], *, rate_hz: Optional[float] = ..., units: Optional[str] = ...) -> Trial: ...
def write(trial: Trial, path: Union[str, os.PathLike]) -> None: ...
def analyze_json(
    trial_or_path: Union[Trial, str],
    *,
    model: str = ...,
    filter: str = ...,
    max_gap: int = ...,
    plane: str = ...,
    release_method: Optional[str] = ...,
    side: Optional[str] = ...,
    rate_hz: Optional[float] = ...,
    units: Optional[str] = ...,
    target: Optional[Tuple[float, float]] = ...,
) -> str: ...
def coord_json(
    paths: Sequence[str],
    *,
    block: int = ...,
    permutations: int = ...,
    seed: int = ...,
    bootstrap: int = ...,
    hold_x: str = ...,
    variables: str = ...,
    model: str = ...,
    filter: str = ...,
    max_gap: int = ...,
    target: Optional[Tuple[float, float]] = ...,
) -> str: ...
