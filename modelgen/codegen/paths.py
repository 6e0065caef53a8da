"""Where the templates, the checked-in generated sources and the build cache are, in a source checkout and in an installed wheel."""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from ..errors import BuildError

__all__ = ["PACKAGE", "SOURCE_TREE", "TEMPLATES", "GENERATED", "installed", "cache_root", "inside_package"]

#: The folder of the ``modelgen`` package itself.
PACKAGE = Path(str(resources.files("modelgen")))


def _layout():
    # A wheel carries templates/ and generated/ as package data (pyproject.toml maps them to
    # modelgen/_templates and modelgen/_generated); a source checkout (editable or on PYTHONPATH)
    # has them beside the package, at the top of the repository.
    if (PACKAGE / "_templates").is_dir():
        return None, PACKAGE / "_templates", PACKAGE / "_generated"
    root = PACKAGE.parent
    return root, root / "templates", root / "generated"


_SOURCE_TREE, _TEMPLATES, _GENERATED = _layout()
#: The repository root in a source checkout; ``None`` in an installed package.
SOURCE_TREE: Path | None = _SOURCE_TREE
#: The jinja2 templates of the generated C.
TEMPLATES: Path = _TEMPLATES
#: The checked-in generated C sources, one folder per model.
GENERATED: Path = _GENERATED


def installed() -> bool:
    """Whether modelgen runs from an installed package (a wheel) rather than a source checkout."""
    return SOURCE_TREE is None


def inside_package(path: Path | str) -> bool:
    """Whether ``path`` lies inside the installed package (where modelgen never writes)."""
    path = Path(path).resolve()
    return installed() and (path == PACKAGE.resolve() or PACKAGE.resolve() in path.parents)


def cache_root() -> tuple[Path, str]:
    """The folder of the build cache and where that choice comes from.

    ``$MODELGEN_CACHE`` when set; else, in a source checkout,
    ``.cache/modelgen`` in the repository (gitignored: each checkout keeps the
    builds of its own sources, and cleaning the checkout clears them); else
    the user's cache folder, ``$XDG_CACHE_HOME/modelgen`` or
    ``~/.cache/modelgen``. Never inside the installed package.

    Returns
    -------
    (folder, origin) : the cache folder, and a phrase naming where it came
        from, for error messages.

    Raises
    ------
    BuildError
        If ``$MODELGEN_CACHE`` points inside the installed package.
    """
    env = os.environ.get("MODELGEN_CACHE")
    if env:
        folder, origin = Path(env).expanduser(), "set by MODELGEN_CACHE"
    elif SOURCE_TREE is not None:
        folder, origin = SOURCE_TREE / ".cache" / "modelgen", "the source checkout's default; set MODELGEN_CACHE to change it"
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        base = Path(xdg) if xdg and Path(xdg).is_absolute() else Path.home() / ".cache"   # XDG: ignore a relative path
        folder, origin = base / "modelgen", "the user cache; set MODELGEN_CACHE to change it"
    if inside_package(folder):
        raise BuildError(f"the build cache {folder} ({origin}) is inside the installed package; "
                         f"set MODELGEN_CACHE to a folder of your own")
    return folder, origin
