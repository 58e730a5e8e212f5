"""The one locator of the workspace's ``config/`` directory, and its YAML reader.

Every package finds its files (geometry.yaml, plant.yaml, controllers*.yaml,
scenarios/) here, in this order:

1. ``$HEXAPOD_CONFIG_DIR`` when set (scripts/env.sh sets it to the repository's config/);
2. the first ancestor directory of this module holding ``config/geometry.yaml``: the
   source tree, or a workspace whose ``install/`` holds this package;
3. the installed share directory ``share/hexapod_kinematics/config`` (this package
   installs the repository's config/ there: it is the base every other package uses).
"""
from __future__ import annotations

import os
import pathlib
from typing import Any

#: The one environment variable that moves the configuration.
CONFIG_DIR_ENV = "HEXAPOD_CONFIG_DIR"


class ConfigError(ValueError):
    """A configuration file is missing or unreadable; the message names the file."""


def config_dir() -> pathlib.Path:
    """The configuration directory (see the module docstring for the search order)."""
    env = os.environ.get(CONFIG_DIR_ENV)
    if env:
        path = pathlib.Path(env)
        if not path.is_dir():
            raise ConfigError(f"${CONFIG_DIR_ENV} = {env!r} is not a directory")
        return path
    for parent in pathlib.Path(__file__).resolve().parents:
        if (parent / "config" / "geometry.yaml").is_file():
            return parent / "config"
    try:
        from ament_index_python.packages import get_package_share_directory
        share = pathlib.Path(get_package_share_directory("hexapod_kinematics")) / "config"
    except Exception as exc:  # noqa: BLE001  (no ament index: not installed)
        raise ConfigError(f"no config/ directory found (set ${CONFIG_DIR_ENV}): {exc}") from None
    if not share.is_dir():
        raise ConfigError(f"no config/ directory found (set ${CONFIG_DIR_ENV}; not in {share})")
    return share


def config_file(name: str | os.PathLike) -> pathlib.Path:
    """``name`` as given when absolute, else inside :func:`config_dir`."""
    path = pathlib.Path(name)
    return path if path.is_absolute() else config_dir() / path


def find_named_file(name_or_path: str | os.PathLike, folder: str, kind: str) -> pathlib.Path:
    """A ``kind`` file (scenario, study): ``name_or_path`` when it exists, else
    ``config/<folder>/NAME.yaml``; ConfigError naming the known names otherwise."""
    path = pathlib.Path(name_or_path)
    if path.is_file():
        return path
    if not str(name_or_path).endswith((".yaml", ".yml")):
        candidate = config_dir() / folder / f"{name_or_path}.yaml"
        if candidate.is_file():
            return candidate
        names = sorted(p.stem for p in (config_dir() / folder).glob("*.yaml"))
        raise ConfigError(f"{kind} {str(name_or_path)!r}: no such file or name (names: {', '.join(names)})")
    raise ConfigError(f"{path}: no such file")


def read_named_yaml(name_or_path: str | os.PathLike, folder: str, kind: str) -> tuple[pathlib.Path, Any]:
    """:func:`find_named_file` then :func:`read_yaml`: the file's path and its document;
    ConfigError naming the name or the file."""
    path = find_named_file(name_or_path, folder, kind)
    return path, read_yaml(path)


def read_yaml(path: str | os.PathLike) -> Any:
    """The YAML document of ``path``; ConfigError naming the file when it is missing or
    not YAML."""
    import yaml

    path = pathlib.Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such file")
    try:
        return yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({exc})") from None


def nominal_cylinder() -> dict[str, float]:
    """The rig's nominal cylinder, ``cylinder`` of ``table1.yaml`` (paper Table 1, SI,
    keyed by the plant's parameter names): the plant profiles and the controller's model
    both start from it."""
    path = config_file("table1.yaml")
    section = (read_yaml(path) or {}).get("cylinder")
    if not isinstance(section, dict) or not section:
        raise ConfigError(f"{path}: cylinder: must be a mapping of parameter values")
    out = {}
    for key, value in section.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{path}: cylinder.{key}: must be a number, got {value!r}")
        out[str(key)] = float(value)
    return out
