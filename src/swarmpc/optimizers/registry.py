"""Optimizers by name, as in nevergrad's registry (Rapin and Teytaud, "Nevergrad - A
gradient-free optimization platform", 2018, https://GitHub.com/FacebookResearch/Nevergrad).

``cgwo``, ``de``, ``gwo``, ``pso`` and ``ipopt`` (casadi loads on use) are registered on import.
Another optimizer joins with :func:`register`; it needs a constructor
``cls(population_size=..., iterations=..., params=...)``, a class attribute ``params_type`` (its
frozen parameter dataclass) and to be an :class:`~swarmpc.optimizers.base.Optimizer`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from swarmpc.errors import ScenarioError
from swarmpc.optimizers.base import Optimizer
from swarmpc.optimizers.cgwo import CGWO
from swarmpc.optimizers.de import DE
from swarmpc.optimizers.gwo import GWO
from swarmpc.optimizers.ipopt import IPOPT
from swarmpc.optimizers.pso import PSO

__all__ = ["available", "make", "make_params", "params_type", "register"]

_REGISTRY: dict[str, type] = {}


def register(name: str, cls: type) -> None:
    """Register optimizer class ``cls`` under ``name``.

    Raises
    ------
    ValueError
        If ``name`` is taken by another class, ``cls`` is not an
        :class:`~swarmpc.optimizers.base.Optimizer` or has no ``params_type`` dataclass.
    """
    if not isinstance(name, str) or not name:
        raise ValueError("optimizer name must be a non-empty string")
    if not (isinstance(cls, type) and issubclass(cls, Optimizer)):
        raise ValueError(f"{cls!r} is not an Optimizer")
    params_cls = getattr(cls, "params_type", None)
    if not (isinstance(params_cls, type) and dataclasses.is_dataclass(params_cls)):
        raise ValueError(f"{cls!r} needs a class attribute params_type (a dataclass)")
    existing = _REGISTRY.get(name)
    if existing is not None and existing is not cls:
        raise ValueError(f"optimizer name {name!r} is already registered to {existing!r}")
    _REGISTRY[name] = cls


def available() -> tuple[str, ...]:
    """Registered names, sorted."""
    return tuple(sorted(_REGISTRY))


def _lookup(name: str) -> type:
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise ScenarioError("solver.algorithm", name, "one of " + ", ".join(available())) from None


def params_type(name: str) -> type:
    """The frozen parameter dataclass of optimizer ``name`` (unknown name: ScenarioError)."""
    cls: type = getattr(_lookup(name), "params_type")  # noqa: B009 - checked in register
    return cls


def make_params(name: str, values: Mapping[str, Any] | None = None) -> Any:
    """Parameters of optimizer ``name`` from a scenario sub-table such as ``[solver.cgwo]``.

    A key that is not a field of the algorithm raises
    ``ScenarioError("solver.<name>.<key>", ...)``; bad values raise from the dataclass itself.
    """
    cls = params_type(name)
    values = dict(values or {})
    fields = [f.name for f in dataclasses.fields(cls)]
    for key in values:
        if key not in fields:
            expected = "one of " + ", ".join(fields) if fields else "no keys"
            raise ScenarioError(f"solver.{name}.{key}", values[key], expected)
    return cls(**values)


def make(
    name: str,
    population_size: int = 30,
    iterations: int = 30,
    params: Any = None,
) -> Optimizer[Any]:
    """Build optimizer ``name``.

    Parameters
    ----------
    name
        Registered name (unknown: ``ScenarioError("solver.algorithm", ...)``).
    population_size
        P >= 4.
    iterations
        Iterations >= 1 after the initial batch.
    params
        An instance of :func:`params_type` ``(name)``, or ``None`` for its defaults.
    """
    cls = _lookup(name)
    optimizer: Optimizer[Any] = cls(
        population_size=population_size, iterations=iterations, params=params
    )
    return optimizer


register(CGWO.name, CGWO)
register(DE.name, DE)
register(GWO.name, GWO)
register(PSO.name, PSO)
register(IPOPT.name, IPOPT)
