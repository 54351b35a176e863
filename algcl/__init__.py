"""algcl: ray tracing algebraic surfaces P(x, y, ...) = 0 with OpenCL.

The pipeline, one module per stage: `parse` (equation file -> tree), `compiler` (tree -> exact
polynomials -> OpenCL C), `program` (the OpenCL program with its root finders, and its build),
`render` (running the kernels), `write` (images through OpenImageIO). `scene.Scene` ties them
together.

>>> import algcl
>>> algcl.parse("x^2 + y^2 + z^2 - 1").surface.degree
2
"""

import sys as _sys
import types as _types
from pathlib import Path as _Path

# In a checkout, algcl/ holds the modules and its siblings kernels/ and surfaces/ are the packages
# algcl.kernels and algcl.surfaces (setup.cfg's package_dir), so that `import algcl` from the
# checkout's root, where this folder comes first on sys.path, finds them as an install does.
if not (_Path(__file__).parent / "kernels").is_dir() and (
        _Path(__file__).parent.parent / "kernels" / "__init__.py").is_file():
    __path__.append(str(_Path(__file__).parent.parent))

from .errors import AlgclError, EqError  # noqa: E402
from .version import __version__  # noqa: E402

__all__ = ["AlgclError", "EqError", "Image", "Scene", "__version__", "load", "parse", "shipped_surfaces"]

# Image, Scene, load, parse and shipped_surfaces are imported at their first use (PEP 562), so that
# `algcl render` sent to a server (`algcl.server`) starts without numpy: `import algcl` alone loads
# only the errors and the version.
_LAZY = {"Image": "image", "Scene": "scene", "load": "scene", "parse": "scene", "shipped_surfaces": "scene"}


def __getattr__(name: str):
    import importlib

    if name in _LAZY:
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    if (_Path(__file__).parent / f"{name}.py").is_file():  # a module, as `algcl.device` after `import algcl`
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'algcl' has no attribute '{name}'")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


class _Package(_types.ModuleType):
    """algcl's module type: importing the submodule algcl.parse does not hide the function
    algcl.parse (the import system sets a package's attribute to each submodule it loads)."""

    def __setattr__(self, name: str, value) -> None:
        if name == "parse" and isinstance(value, _types.ModuleType):
            return
        super().__setattr__(name, value)


_sys.modules[__name__].__class__ = _Package
