"""YAML files a user gives mobman (base controller and drive profiles): read and parsed with one-line errors."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from mobman._validation import read_text
from mobman.errors import InputError


def read_yaml(path: str | Path, what: str) -> Any:
    """The parsed YAML of ``path``, ``what`` naming it in errors ("the base profile").

    Raises:
        InputError: the file cannot be read (missing, a directory, not UTF-8) or is not YAML.
    """
    import yaml

    where = str(path)
    text = read_text(path, what)
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise InputError(f"{where} is not YAML: {' '.join(str(exc).split())}") from None
