"""kr16-models: verified, compiled closed-form kinematics and dynamics of the KUKA KR16.

>>> from kr16_models import KR16
>>> robot = KR16()
>>> robot.fkine([0, 0, 0, 0, 0, 0])[:3, 3].round(3).tolist()
[1.768, 0.0, 0.64]
"""

import importlib

from .model import PARAMETER_NAMES, RobotModel

__all__ = ["KR16", "KR16ArcHW", "Robot", "RobotModel", "PARAMETER_NAMES", "available"]
__version__ = "0.1.0"

# The Robot API needs the compiled extensions; it is imported on first use, so that the
# pure-numpy parts (kr16_models.model, kr16_models.parameters) import without them (the
# generator uses them before anything is built).
_LAZY = {"KR16": "robot", "KR16ArcHW": "robot", "Robot": "robot", "available": "robot"}


def _compiled(module: str):
    """The compiled module ``kr16_models.<module>``, or an ImportError saying how to build it
    (a source tree whose extensions were never built has none)."""
    try:
        return importlib.import_module(f".{module}", __name__)
    except ModuleNotFoundError as error:
        if error.name != f"{__name__}.{module}":
            raise
        from pathlib import Path

        root = Path(__file__).resolve().parent.parent
        how = ("`pip install -e .` (or `python setup.py build_ext --inplace`) in " + str(root)
               if (root / "setup.py").is_file() else "`pip install --force-reinstall kr16-models`")
        raise ImportError(f"kr16_models: the compiled module {module!r} is not built in "
                          f"{Path(__file__).parent}; build the extensions with {how}") from None


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
