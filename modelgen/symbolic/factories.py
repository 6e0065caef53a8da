"""Models named on the command line: a registered name, ``FILE.py:FACTORY`` or ``package.module:FACTORY``."""

from __future__ import annotations

import importlib
import importlib.util
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import BuildError
from .registry import MODELS

if TYPE_CHECKING:
    from .model import Model

__all__ = ["model_from_spec"]


def _module(where: str, spec: str):
    if where.endswith(".py") or "/" in where or "\\" in where:
        path = Path(where)
        if not path.is_file():
            raise BuildError(f"--model {spec!r}: no such file {where!r}")
        name = f"_modelgen_user_{path.stem}"
        loader_spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(loader_spec)
        try:
            loader_spec.loader.exec_module(module)
        except Exception as exc:
            raise BuildError(f"--model {spec!r}: importing {where} raised {type(exc).__name__}: {exc}") from None
        return module
    try:
        return importlib.import_module(where)
    except ImportError as exc:
        raise BuildError(f"--model {spec!r}: cannot import module {where!r} ({exc})") from None
    except Exception as exc:
        raise BuildError(f"--model {spec!r}: importing {where} raised {type(exc).__name__}: {exc}") from None


def model_from_spec(spec: str) -> Model:
    """The :class:`Model` that ``spec`` names: a registered model, ``FILE.py:FACTORY`` or ``package.module:FACTORY``.

    ``FACTORY`` is called with no arguments and must return a Model.

    Raises
    ------
    BuildError
        If the file or module does not exist or fails to import, it has no
        ``FACTORY``, the factory raises, or it returns something that is not
        a Model; the message names ``spec``.
    """
    if not isinstance(spec, str) or not spec:
        raise BuildError(f"--model must be a registered name, FILE.py:FACTORY or package.module:FACTORY "
                         f"(got {spec!r})")
    if ":" not in spec:
        if spec in MODELS:
            return MODELS[spec]()
        raise BuildError(f"--model {spec!r}: not a registered model ({', '.join(MODELS)}) and not of the form "
                         f"FILE.py:FACTORY or package.module:FACTORY")
    where, _, attr = spec.rpartition(":")
    if not where or not attr.isidentifier():
        raise BuildError(f"--model {spec!r}: expected FILE.py:FACTORY or package.module:FACTORY")
    module = _module(where, spec)
    factory = getattr(module, attr, None)
    if not callable(factory):
        raise BuildError(f"--model {spec!r}: {where} has no callable {attr!r}")
    try:
        model = factory()
    except Exception as exc:
        raise BuildError(f"--model {spec!r}: {attr}() raised {type(exc).__name__}: {exc}") from None
    from .model import Model            # sympy: a model given by file or module has imported it already

    if not isinstance(model, Model):
        kind = type(model).__name__
        raise BuildError(f"--model {spec!r}: {attr}() returned {'an' if kind[0] in 'aeiouAEIOU' else 'a'} {kind}, "
                         f"not a modelgen.Model")
    return model
