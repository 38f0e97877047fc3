"""Wire format of the networked agents (docs/networking.md): versioned, size-bounded JSON.

Every payload is one UTF-8 JSON object with ``version`` (:data:`VERSION`), ``run`` (the run id)
and ``kind``, plus the fields of its kind:

``state`` (world → agent, ``swarmpc/<run>/state/<uav>``)
    ``uav``, ``step``, ``state`` [x, y, θ, v], ``applied`` [a, ω] (the control the plant applied
    at step − 1), ``alive`` (names of the UAVs whose agents take part in this step).
``plan`` (agent → neighbours, ``swarmpc/<run>/plan/<uav>``)
    ``from`` (the relaying UAV), ``step``, ``messages``: a list of
    ``{sender, step, state [4], controls [H][2]}`` (its own message and the ones it forwards).
``control`` (agent → world, ``swarmpc/<run>/control/<uav>``)
    ``uav``, ``step``, ``control`` [a, ω], ``plan`` (the rest of its plan from ``step`` on,
    ``[K][2]``), ``solved``, ``bits`` (trigger bits), ``cost`` (null when not solved),
    ``solve_time_s``, ``evaluations``, ``trace`` (step 0 only, else null), ``counters``.
``hello`` / ``ready`` / ``stop``
    ``uav`` (``"world"`` for the world) — the start-up handshake and the end of the run.

Decoding checks the size (:data:`MAX_PAYLOAD_BYTES`), the JSON, the version, the run id, the
kind and every field (type, shape, finiteness, known UAV names). Anything else raises
:class:`PayloadError`; receivers drop the payload and count it (:class:`DropCounter`).
Floats are written with ``repr`` precision, so a state or plan crosses the wire bit-exact.
"""

from __future__ import annotations

import functools
import json
import math
from collections import Counter
from collections.abc import Collection, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from swarmpc.control.messages import PlanMessage

__all__ = [
    "KINDS",
    "MAX_PAYLOAD_BYTES",
    "VERSION",
    "DropCounter",
    "PayloadError",
    "WireContext",
    "decode",
    "encode",
    "message_size",
    "plan_payload",
    "plan_payload_size",
]

VERSION = 1
MAX_PAYLOAD_BYTES = 64 * 1024
KINDS = ("state", "plan", "control", "hello", "ready", "stop")
WORLD = "world"


class PayloadError(ValueError):
    """A payload that is malformed, oversized or foreign; ``reason`` is a short tag."""

    def __init__(self, reason: str, detail: str = "") -> None:
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason


@dataclass
class DropCounter:
    """Dropped payloads by reason (``oversized``, ``json``, ``version``, ``run``, ...)."""

    reasons: Counter[str] = field(default_factory=Counter)

    def add(self, error: PayloadError) -> None:
        self.reasons[error.reason] += 1

    @property
    def total(self) -> int:
        return sum(self.reasons.values())


@dataclass(frozen=True)
class WireContext:
    """What a receiver knows to judge a payload: run id, UAV names, horizon, steps."""

    run: str
    names: Collection[str]
    horizon: int
    steps: int


def encode(kind: str, run: str, body: Mapping[str, Any]) -> bytes:
    """One payload as bytes; raises :class:`PayloadError` if it would exceed the bound."""
    data = json.dumps(
        {"version": VERSION, "run": run, "kind": kind, **body}, separators=(",", ":")
    ).encode("utf-8")
    if len(data) > MAX_PAYLOAD_BYTES:
        raise PayloadError("oversized", f"{len(data)} bytes > {MAX_PAYLOAD_BYTES}")
    return data


def _fail(reason: str, detail: str = "") -> PayloadError:
    return PayloadError(reason, detail)


def _int(obj: Mapping[str, Any], key: str, low: int, high: int) -> int:
    value = obj.get(key)
    if not isinstance(value, int) or isinstance(value, bool) or not low <= value <= high:
        raise _fail("field", f"{key} must be an integer in [{low}, {high}]")
    return value


def _name(obj: Mapping[str, Any], key: str, names: Collection[str]) -> str:
    value = obj.get(key)
    if not isinstance(value, str) or value not in names:
        raise _fail("field", f"{key} must be a known UAV name")
    return value


def _floats(value: Any, shape: tuple[int, ...], key: str, finite: bool = True) -> np.ndarray:
    """A nested list of numbers of exactly ``shape`` (-1: any length >= 0) as a float array."""

    def ok(v: Any) -> bool:
        return isinstance(v, int | float) and not isinstance(v, bool)

    def walk(v: Any, depth: int) -> None:
        if depth == len(shape):
            if not ok(v) or (finite and not math.isfinite(v)):
                raise _fail("field", f"{key} must hold finite numbers")
            return
        if not isinstance(v, list) or (shape[depth] >= 0 and len(v) != shape[depth]):
            raise _fail("field", f"{key} must have shape {shape}")
        for item in v:
            walk(item, depth + 1)

    walk(value, 0)
    array = np.asarray(value, dtype=float)
    return array.reshape([len(value), *shape[1:]] if shape and shape[0] < 0 else shape)


def decode(data: bytes, kind: str, ctx: WireContext) -> dict[str, Any]:
    """Check and parse a payload of ``kind``; raises :class:`PayloadError`.

    Returns the JSON object with arrays as numpy arrays (``state``, ``applied``, ``control``,
    ``plan``, ``trace``) and plan messages as
    :class:`~swarmpc.control.messages.PlanMessage` objects.
    """
    if len(data) > MAX_PAYLOAD_BYTES:
        raise _fail("oversized", f"{len(data)} bytes")
    try:
        obj = json.loads(bytes(data).decode("utf-8"))
    except (ValueError, RecursionError) as exc:  # UnicodeDecodeError is a ValueError
        raise _fail("json", type(exc).__name__) from None
    if not isinstance(obj, dict):
        raise _fail("json", "not an object")
    if obj.get("version") != VERSION:
        raise _fail("version", repr(obj.get("version"))[:40])
    if obj.get("run") != ctx.run:
        raise _fail("run", repr(obj.get("run"))[:40])
    if obj.get("kind") != kind:
        raise _fail("kind", repr(obj.get("kind"))[:40])
    if kind in ("hello", "ready"):
        _name(obj, "uav", [*ctx.names, WORLD])
    elif kind == "state":
        _name(obj, "uav", ctx.names)
        _int(obj, "step", 0, ctx.steps)
        obj["state"] = _floats(obj.get("state"), (4,), "state")
        obj["applied"] = _floats(obj.get("applied"), (2,), "applied")
        alive = obj.get("alive")
        if not isinstance(alive, list) or not all(
            isinstance(n, str) and n in ctx.names for n in alive
        ):
            raise _fail("field", "alive must list known UAV names")
    elif kind == "plan":
        _decode_plan(obj, ctx)
    elif kind == "control":
        _decode_control(obj, ctx)
    return obj


def _decode_plan(obj: dict[str, Any], ctx: WireContext) -> None:
    _name(obj, "from", ctx.names)
    step = _int(obj, "step", 0, ctx.steps)
    raw = obj.get("messages")
    if not isinstance(raw, list) or len(raw) > len(ctx.names):
        raise _fail("field", "messages must be a list of at most one per UAV")
    messages = []
    for m in raw:
        if not isinstance(m, dict):
            raise _fail("field", "a message must be an object")
        messages.append(
            PlanMessage(
                sender=_name(m, "sender", ctx.names),
                step=_int(m, "step", 0, step),
                state=_floats(m.get("state"), (4,), "state"),
                controls=_floats(m.get("controls"), (ctx.horizon, 2), "controls"),
            )
        )
    obj["messages"] = messages


def _decode_control(obj: dict[str, Any], ctx: WireContext) -> None:
    _name(obj, "uav", ctx.names)
    _int(obj, "step", 0, ctx.steps)
    obj["control"] = _floats(obj.get("control"), (2,), "control")
    plan = _floats(obj.get("plan"), (-1, 2), "plan")
    if plan.shape[0] > ctx.horizon:
        raise _fail("field", "plan longer than the horizon")
    obj["plan"] = plan
    if not isinstance(obj.get("solved"), bool):
        raise _fail("field", "solved must be true or false")
    _int(obj, "bits", 0, 255)
    _int(obj, "evaluations", 0, 2**53)
    cost = obj.get("cost")
    if cost is not None and (not isinstance(cost, int | float) or isinstance(cost, bool)):
        raise _fail("field", "cost must be a number or null")
    seconds = obj.get("solve_time_s")
    if not isinstance(seconds, int | float) or isinstance(seconds, bool) or not seconds >= 0:
        raise _fail("field", "solve_time_s must be a number >= 0")
    trace = obj.get("trace")
    obj["trace"] = None if trace is None else _floats(trace, (-1,), "trace", finite=False)
    counters = obj.get("counters")
    if not isinstance(counters, dict) or not all(
        isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in counters.values()
    ):
        raise _fail("field", "counters must map names to integers >= 0")


def _message(m: PlanMessage) -> dict[str, Any]:
    return {
        "sender": m.sender,
        "step": m.step,
        "state": m.state.tolist(),
        "controls": np.asarray(m.controls).tolist(),
    }


def plan_payload(run: str, sender: str, step: int, messages: list[PlanMessage]) -> bytes:
    """The ``plan`` payload a UAV publishes in one exchange round."""
    return encode(
        "plan", run, {"from": sender, "step": step, "messages": [_message(m) for m in messages]}
    )


def message_size(m: PlanMessage) -> int:
    """Bytes one message takes inside a ``plan`` payload."""
    return len(json.dumps(_message(m), separators=(",", ":")).encode("utf-8"))


def plan_payload_size(run: str, sender: str, step: int, sizes: list[int]) -> int:
    """``len(plan_payload(run, sender, step, msgs))`` from the messages' :func:`message_size`."""
    # JSON writes the step as str(step): the rest of an empty payload is the same at every step.
    header = _empty_plan_size(run, sender) + len(str(step))
    return header + sum(sizes) + max(len(sizes) - 1, 0)


@functools.lru_cache(maxsize=4096)
def _empty_plan_size(run: str, sender: str) -> int:
    """Bytes of an empty ``plan`` payload of ``sender``, less the digits of its step."""
    return len(plan_payload(run, sender, 0, [])) - 1
