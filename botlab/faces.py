"""Package faces whose public names load on first use (PEP 562).

A package that holds numba kernels or OpenCV lists its public names here once, so
`from botlab.slam import SlamNode` works while `import botlab.slam.params` stays
light (the CLI's --help, the config loader). Type checkers read the same names from
the package's `if TYPE_CHECKING:` imports.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable


def lazy_face(package: str, exports: dict[str, str]) -> tuple[list[str], Callable[[str], object], Callable[[], list[str]]]:
    """(__all__, __getattr__, __dir__) for `package`, whose names map to the modules that define them."""

    def __getattr__(name: str) -> object:
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(importlib.import_module(module), name)

    def __dir__() -> list[str]:
        return sorted(set(exports) | set(importlib.import_module(package).__dict__))

    return sorted(exports), __getattr__, __dir__
