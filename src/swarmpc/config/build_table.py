"""Building a config record from a raw table: its keys checked against the record's fields,
errors re-labelled with the entry's index (``uav[1].name``). Used by the scenario reader
(:mod:`swarmpc.config.load`) and the mission tables' reader (:mod:`swarmpc.config.mission_read`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from typing import Any

from swarmpc.config.checks import MISSING, check_keys, check_table, check_table_list
from swarmpc.errors import ScenarioError

__all__ = ["build", "build_list", "located"]


@contextmanager
def located(generic: str, specific: str) -> Iterator[None]:
    """Re-label errors raised as ``generic.<field>`` (e.g. ``uav.name``) as ``specific.<field>``."""
    try:
        yield
    except ScenarioError as error:
        if error.field == generic or error.field.startswith(generic + "."):
            field_name = specific + error.field[len(generic) :]
            raise ScenarioError(field_name, error.value, error.expected) from None
        raise


def build(cls: Any, raw: Any, where: str, defaults: Mapping[str, Any] | None = None) -> Any:
    """Check the keys of table ``raw`` against the fields of ``cls`` and construct it."""
    table = check_table(raw, where)
    names = [f.name for f in dataclasses.fields(cls) if f.init]
    check_keys(table, where, names)
    kwargs: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if f.name in table:
            kwargs[f.name] = table[f.name]
        elif defaults is not None and f.name in defaults:
            kwargs[f.name] = defaults[f.name]
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            kwargs[f.name] = MISSING
    return cls(**kwargs)


def build_list(cls: Any, raw: Any, where: str) -> tuple[Any, ...]:
    items = []
    for k, entry in enumerate(check_table_list(raw, where)):
        with located(where, f"{where}[{k}]"):
            items.append(build(cls, entry, f"{where}[{k}]"))
    return tuple(items)
