"""prism's exceptions and warning, raised by the extension with the message text the
CLI prints for the same failure (``path:line:column: ...`` for scene errors)."""


class PrismError(Exception):
    """Any failure prism itself reports."""


class SceneError(PrismError):
    """A scene or asset file (mesh, texture) is malformed or holds a value out of range."""


class FileError(PrismError, OSError):
    """A file could not be read or written."""


class UsageError(PrismError, ValueError):
    """An argument prism's own checks refuse (spp 0, a grid sampler's non-square spp...)."""


class GpuError(PrismError):
    """No adapter was found, the device could not be opened, or the GPU failed."""


class PrismWarning(UserWarning):
    """What the CLI prints as ``warning:`` (a scene without lights, an outdated driver)."""
