"""The ``share/PKG`` directory of an installed ROS package, found also without a sourced environment.

The ament index first (the prefixes of ``$AMENT_PREFIX_PATH``, as ``ros2 run`` searches them),
then the install prefixes of this interpreter (``sys.prefix``: a venv holding the ROS wheels,
with this package linked in by ``tools/bootstrap.sh``) and of this package (``colcon build``:
``PREFIX/lib/pythonX.Y/site-packages/cdpr_reconfig_ros``). No ROS imports.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

#: The ament index marker of an installed package, relative to its prefix.
PACKAGES = Path("share", "ament_index", "resource_index", "packages")
#: This package's own source tree (an editable install or a checkout on PYTHONPATH).
SOURCE_TREE = Path(__file__).resolve().parents[1]


class NotInstalled(LookupError):
    """No prefix searched holds the package."""


def prefixes() -> list[Path]:
    """The install prefixes searched, in order, without duplicates."""
    listed = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    site = next((p for p in Path(__file__).resolve().parents if p.name in ("site-packages", "dist-packages")), None)
    own = [site.parents[2]] if site else []  # PREFIX/lib/pythonX.Y/site-packages
    return list(dict.fromkeys([*listed, Path(sys.prefix), *own]))


def share_directory(package: str) -> Path:
    """``PREFIX/share/PACKAGE`` of the first prefix whose ament index lists ``package``."""
    searched = prefixes()
    for prefix in searched:
        if (prefix / PACKAGES / package).is_file():
            return prefix / "share" / package
    raise NotInstalled(f"package {package!r} not found in {', '.join(map(str, searched))}")


def package_file(*parts: str) -> Path:
    """A file this package installs to its share directory (``config/...``), else the source
    tree's; raises NotInstalled naming the paths tried."""
    tried = []
    try:
        tried.append(share_directory("cdpr_reconfig_ros").joinpath(*parts))
    except NotInstalled:
        pass
    tried.append(SOURCE_TREE.joinpath(*parts))
    for path in tried:
        if path.is_file():
            return path
    raise NotInstalled(f"{Path(*parts)} is not installed (tried {', '.join(map(str, tried))})")
