# Type stubs for the extension (src/python.rs); the docstrings there say what each does.
import os
from typing import Any, Literal, Optional, Union

import numpy as np
import numpy.typing as npt

Image = npt.NDArray[np.float32]
"""H x W x 3, linear RGB."""

__version__: str

class Scene:
    width: int
    height: int
    spp: int
    source: str
    warnings: list[str]
    triangles: int
    def render(
        self,
        spp: Optional[int] = None,
        seed: Optional[int] = None,
        sampler: Optional[
            Literal["sobol", "center", "grid", "random", "jittered", "poisson", "adaptive"]
        ] = None,
        target_error: Optional[float] = None,
        time_limit: Optional[float] = None,
        width: Optional[int] = None,
        height: Optional[int] = None,
        max_depth: Optional[int] = None,
        *,
        filter: Optional[Literal["box", "tent", "gaussian"]] = None,
        adaptive_threshold: Optional[float] = None,
        aovs: Optional[Union[str, list[str]]] = None,
    ) -> Union[
        tuple[Image, dict[str, Any]],
        tuple[Image, dict[str, Any], dict[str, npt.NDArray[Any]]],
    ]: ...
    """With aovs, (image, stats, layers); else (image, stats)."""

def load(source: Union[str, os.PathLike[str]]) -> Scene: ...
def loads(text: str, base_dir: Optional[Union[str, os.PathLike[str]]] = None) -> Scene: ...
def trace(
    scene: Scene,
    origins: npt.ArrayLike,
    directions: npt.ArrayLike,
    any_hit: bool = False,
    t_min: float = 0.0,
    t_max: Optional[float] = None,
) -> dict[str, npt.NDArray[Any]]: ...
def diff(
    a: npt.ArrayLike, b: npt.ArrayLike, metric: Literal["flip", "rmse", "psnr"] = "flip"
) -> float: ...
def read_image(path: Union[str, os.PathLike[str]]) -> Image: ...
def read_channels(path: Union[str, os.PathLike[str]]) -> dict[str, npt.NDArray[Any]]: ...
def write_image(path: Union[str, os.PathLike[str]], image: npt.ArrayLike) -> None: ...
def device() -> str: ...
