"""prism: a GPU compute-shader ray tracer, from Python.

    import prism
    scene = prism.load("scenes/minimal.toml")
    image, stats = scene.render(spp=64, seed=1)   # H x W x 3 float32, linear RGB
    print(stats["estimated_rmse"], prism.diff(reference, image, "flip"))

One GPU device per process, opened on first use (PRISM_BACKEND, PRISM_ADAPTER and
PRISM_CACHE_DIR as for the CLI). Renders, traces and comparisons release the GIL.
"""

from ._errors import FileError, GpuError, PrismError, PrismWarning, SceneError, UsageError
from ._prism import (
    Scene,
    __version__,
    device,
    diff,
    load,
    loads,
    read_channels,
    read_image,
    trace,
    write_image,
)

# Shown as prism.SceneError etc. in tracebacks, where users catch them.
for _class in (FileError, GpuError, PrismError, PrismWarning, SceneError, UsageError):
    _class.__module__ = __name__
del _class

__all__ = [
    "FileError",
    "GpuError",
    "PrismError",
    "PrismWarning",
    "Scene",
    "SceneError",
    "UsageError",
    "__version__",
    "device",
    "diff",
    "load",
    "loads",
    "read_channels",
    "read_image",
    "trace",
    "write_image",
]
