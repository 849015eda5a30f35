"""Where an arm's model file is: ``package://`` URLs and paths to files.

A scenario names an arm's model (docs/adding_an_arm.md) as

- ``package://coop/...``: the project's own models (models/, package data of
  ``coopmanip.models``), e.g. the planar arms ``package://coop/arms/arm_a.sdf``;
- ``package://example-robot-data/...``: the robots of the installed Python
  distribution ``example-robot-data`` (pinned in pyproject.toml), under its
  ``cmeel.prefix/share/example-robot-data`` folder, e.g.
  ``package://example-robot-data/robots/ur_description/urdf/ur10_robot.urdf``;
- a path to a URDF or SDFormat file (absolute, or relative to the working
  folder), or a ``file://`` URL.

The same two packages resolve the ``package://`` URIs inside the model files
(the UR meshes, say): ``add_packages`` puts them in a Drake parser's package
map.
"""

import importlib.metadata
from importlib import resources
from pathlib import Path

from coopmanip.systems.common.errors import ModelNotFoundError

COOP_PACKAGE = "coop"
ROBOTS_DISTRIBUTION = "example-robot-data"
# The name the example-robot-data URDFs' package:// URIs use.
ROBOTS_PACKAGE = "example-robot-data"
ROBOTS_SHARE = "cmeel.prefix/share/example-robot-data"
# The file formats an arm model may have, by suffix: what Drake's parser reads
# and the model-text treatment (systems/arms/model_text.py) knows.
FORMATS = {".urdf": "urdf", ".sdf": "sdf"}


def coop_path():
    """The folder ``package://coop/`` stands for (installed unzipped, a real folder)."""
    return Path(str(resources.files("coopmanip.models")))


def robots_path():
    """The folder ``package://example-robot-data/`` stands for."""
    try:
        dist = importlib.metadata.distribution(ROBOTS_DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        raise ModelNotFoundError(
            f"package://{ROBOTS_PACKAGE}/ names the robots of the Python package {ROBOTS_DISTRIBUTION!r}, "
            f"which is not installed (pip install {ROBOTS_DISTRIBUTION})") from None
    path = Path(dist.locate_file(ROBOTS_SHARE))
    if not (path / "robots").is_dir():
        raise ModelNotFoundError(f"{ROBOTS_DISTRIBUTION} {dist.version} has no {ROBOTS_SHARE}/robots folder")
    return path


# The packages a model URL or a model file may name.
PACKAGES = {COOP_PACKAGE: coop_path, ROBOTS_PACKAGE: robots_path}


def resolve(url):
    """The file a model URL names (module docstring).

    Raises:
        ModelNotFoundError: an unknown package, no such file, or a suffix that
            is not one of ``FORMATS``; the message says which.
    """
    text = str(url)
    if text.startswith("package://"):
        package, _, rest = text[len("package://"):].partition("/")
        if package not in PACKAGES:
            raise ModelNotFoundError(f"names the package {package!r}; the packages are "
                                     f"{', '.join(PACKAGES)} (or give a path to the file)")
        path = PACKAGES[package]() / rest
    elif text.startswith("file://"):
        path = Path(text[len("file://"):])
    else:
        path = Path(text).expanduser()
    if not path.is_file():
        raise ModelNotFoundError(f"no such file ({path})")
    if path.suffix.lower() not in FORMATS:
        raise ModelNotFoundError(f"is not a model file Drake reads here (suffix {path.suffix!r}; "
                                 f"one of {', '.join(FORMATS)})")
    return path


def file_format(path):
    """"urdf" or "sdf", from the file's suffix."""
    return FORMATS[Path(path).suffix.lower()]


def add_packages(parser):
    """Puts the packages of ``PACKAGES`` in a Drake parser's package map (once
    each; example-robot-data only where installed)."""
    packages = parser.package_map()
    for name, where in PACKAGES.items():
        if packages.Contains(name):
            continue
        try:
            packages.Add(name, str(where()))
        except ModelNotFoundError:
            continue  # a model that needs it fails to resolve with Drake's own message
