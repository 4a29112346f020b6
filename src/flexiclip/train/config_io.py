"""``config.yaml``: a :class:`~flexiclip.train.config.RunConfig` tree as plain YAML, and back."""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path
from typing import Any

import yaml

from flexiclip.errors import InputError
from flexiclip.io_utils import atomic_write_text
from flexiclip.train.config import RunConfig

__all__ = ["config_to_dict", "config_from_dict", "save_config", "load_config"]


def config_to_dict(cfg: Any) -> dict[str, Any]:
    """Plain dict (lists for tuples, str for paths) of a config dataclass tree."""

    def plain(v: Any) -> Any:
        if dataclasses.is_dataclass(v):
            return {f.name: plain(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, (tuple, list)):
            return [plain(x) for x in v]
        if isinstance(v, Path):
            return str(v)
        return v

    return plain(cfg)


def config_from_dict(cls: type, data: dict[str, Any]) -> Any:
    """Rebuild a config dataclass tree from :func:`config_to_dict` output (unknown keys refused)."""
    if not isinstance(data, dict):
        raise InputError(f"config section for {cls.__name__} must be a mapping")
    hints = typing.get_type_hints(cls)
    names = {f.name: f for f in dataclasses.fields(cls)}
    unknown = set(data) - set(names)
    if unknown:
        raise InputError(f"unknown config keys for {cls.__name__}: {', '.join(sorted(unknown))}")
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        hint = hints.get(key)
        if isinstance(hint, type) and dataclasses.is_dataclass(hint):
            kwargs[key] = config_from_dict(hint, value)
        elif isinstance(value, list) and typing.get_origin(hint) is tuple:
            kwargs[key] = tuple(value)
        else:
            kwargs[key] = value
    return cls(**kwargs)


def save_config(cfg: RunConfig, path: Path) -> None:
    """Write ``cfg`` as YAML to ``path`` atomically (an interrupted write keeps the old file)."""
    atomic_write_text(Path(path), yaml.safe_dump(config_to_dict(cfg), sort_keys=False))


def load_config(path: Path) -> RunConfig:
    """Read a ``config.yaml`` written by :func:`save_config`."""
    try:
        data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise InputError(f"cannot read config {path}: {exc}") from None
    return config_from_dict(RunConfig, data)
