"""Wire format of the networked agents: signed, versioned, size-bounded JSON.

A payload is three parts, at most :data:`MAX_PAYLOAD_BYTES` in all::

    header JSON  b"\\n"  body JSON  MAC (32 bytes)

The header is ``{"version", "run", "kind", "sender", "seq"}``: the run id, the kind of the
body, who sent it (``"world"`` or a UAV name) and the sender's sequence number, strictly
increasing over everything it sends. The MAC is HMAC-SHA256 under the run's key of the header,
the newline and the body bytes exactly as sent, so every field of every kind is covered without
the codec naming them (:mod:`swarmpc.sim.auth` signs and checks). The bodies:

``state`` (world → agent, ``swarmpc/<run>/state/<uav>``)
    ``uav``, ``step``, ``state`` [x, y, θ, v], ``applied`` [a, ω] (the control the plant applied
    at step − 1), ``alive`` (names of the UAVs whose agents take part in this step).
``plan`` (agent → neighbours, ``swarmpc/<run>/plan/<uav>``)
    ``from`` (the relaying UAV), ``step``, ``messages``: a list of
    ``{sender, step, state [4], controls [H][2]}`` (its own message and the ones it forwards).
``control`` (agent → world, ``swarmpc/<run>/control/<uav>``)
    ``uav``, ``step``, ``control`` [a, ω], ``broadcast`` (the controls of the plan message it
    sent at ``step``, from ``step`` on: flown if its agent goes down), ``plan`` (the rest of its
    plan from ``step`` on,
    ``[K][2]``), ``solved``, ``bits`` (trigger bits), ``cost`` (null when not solved),
    ``solve_time_s``, ``evaluations``, ``trace`` (step 0 only, else null), ``counters``,
    ``rejected`` (the payloads it refused, by reason).
``hello`` / ``ready`` / ``stop``
    ``uav`` (``"world"`` for the world) — the start-up handshake and the end of the run.

:func:`parse_body` checks the JSON and every field of a body (type, shape, finite numbers within
:data:`POSITION_LIMIT_M`, :data:`HEADING_LIMIT_RAD` and the scenario's speed and input boxes,
known UAV names). A failed check raises :class:`PayloadError` with a short reason; receivers
drop the payload and count it (:class:`DropCounter`). Floats are written with ``repr``
precision, so a state or plan crosses the wire bit-exact.
"""

from __future__ import annotations

import functools
import json
import math
from collections import Counter
from collections.abc import Collection, Iterable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from swarmpc.control.messages import PlanMessage

if TYPE_CHECKING:
    from swarmpc.config.load import Scenario

__all__ = [
    "KINDS",
    "MAC_BYTES",
    "MAX_PAYLOAD_BYTES",
    "REASONS",
    "VERSION",
    "WORLD",
    "DropCounter",
    "PayloadError",
    "WireContext",
    "body_bytes",
    "message_size",
    "parse_body",
    "plan_body",
    "plan_payload_size",
    "wire_context",
]

VERSION = 2
MAX_PAYLOAD_BYTES = 64 * 1024
MAC_BYTES = 32
KINDS = ("state", "plan", "control", "hello", "ready", "stop")
WORLD = "world"
# A sequence number of as many digits as time.time_ns() has (until 2286): sizes of payloads
# the in-process transport counts without sending them.
NOMINAL_SEQ = 10**18
POSITION_LIMIT_M = 1.0e7  # |x|, |y|: 10 000 km from the origin
HEADING_LIMIT_RAD = 1.0e6
# Why a payload was refused (the keys of ``rejected_by_reason`` in summary.json).
REASONS = (
    "oversized", "frame", "json", "version", "run", "kind", "sender", "mac", "replay",
    "field", "number", "rate",
)  # fmt: skip


class PayloadError(ValueError):
    """A payload that is malformed, oversized, forged or foreign; ``reason`` is a short tag."""

    def __init__(self, reason: str, detail: str = "") -> None:
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason


@dataclass
class DropCounter:
    """Refused payloads by reason (one of :data:`REASONS`)."""

    reasons: Counter[str] = field(default_factory=Counter)

    def add(self, error: PayloadError) -> None:
        self.reasons[error.reason] += 1

    @property
    def total(self) -> int:
        return sum(self.reasons.values())


@dataclass(frozen=True)
class WireContext:
    """What a receiver knows to judge a payload.

    ``run`` id, UAV ``names``, ``horizon``, ``steps`` of the run; ``speed``, ``accel`` and
    ``yaw_rate``: the scenario's boxes (m/s, m/s², rad/s) that states and plan controls must lie
    in (None: no box, only finite numbers within the position and heading limits).
    """

    run: str
    names: Collection[str]
    horizon: int
    steps: int
    speed: tuple[float, float] | None = None
    accel: tuple[float, float] | None = None
    yaw_rate: tuple[float, float] | None = None


def wire_context(run: str, names: Collection[str], horizon: int, scenario: Scenario) -> WireContext:
    """The :class:`WireContext` of a run of ``scenario``."""
    lim = scenario.limits
    return WireContext(
        run,
        names,
        horizon,
        scenario.simulation.steps,
        speed=tuple(lim.speed_mps),  # type: ignore[arg-type]
        accel=tuple(lim.accel_mps2),  # type: ignore[arg-type]
        yaw_rate=tuple(lim.yaw_rate_radps),  # type: ignore[arg-type]
    )


def body_bytes(body: Mapping[str, Any]) -> bytes:
    """The JSON bytes of a body (compact; floats at round-trip precision)."""
    return json.dumps(body, separators=(",", ":")).encode("utf-8")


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
            if not ok(v):
                raise _fail("field", f"{key} must hold numbers")
            if finite and not math.isfinite(v):
                raise _fail("number", f"{key} must hold finite numbers")
            return
        if not isinstance(v, list) or (shape[depth] >= 0 and len(v) != shape[depth]):
            raise _fail("field", f"{key} must have shape {shape}")
        for item in v:
            walk(item, depth + 1)

    walk(value, 0)
    array = np.asarray(value, dtype=float)
    return array.reshape([len(value), *shape[1:]] if shape and shape[0] < 0 else shape)


def _inside(values: Iterable[float], box: tuple[float, float] | None, key: str) -> None:
    """Raise ``number`` unless every value lies in ``box`` (None: no box). Plain floats: a
    comparison in Python costs less than a numpy reduction over a handful of numbers."""
    if box is None:
        return
    low, high = box
    for v in values:
        if not low <= v <= high:
            raise _fail("number", f"{key} outside [{low:g}, {high:g}]")


def _state(value: Any, key: str, ctx: WireContext) -> np.ndarray:
    """A state [x, y, θ, v] of finite numbers inside the position, heading and speed limits."""
    state = _floats(value, (4,), key)
    x, y, heading, speed = value  # checked: four finite numbers
    if max(abs(x), abs(y)) > POSITION_LIMIT_M:
        raise _fail("number", f"{key} position beyond {POSITION_LIMIT_M:g} m")
    if abs(heading) > HEADING_LIMIT_RAD:
        raise _fail("number", f"{key} heading beyond {HEADING_LIMIT_RAD:g} rad")
    _inside((speed,), ctx.speed, f"{key} speed")
    return state


def _controls(value: Any, shape: tuple[int, ...], key: str, ctx: WireContext) -> np.ndarray:
    """Controls [..][a, ω] inside the input box widened to hold 0 (a plan not yet solved)."""
    controls = _floats(value, shape, key)
    rows = value if len(shape) == 2 else [value]  # checked: rows of two finite numbers
    for col, box in enumerate((ctx.accel, ctx.yaw_rate)):
        wide = None if box is None else (min(box[0], 0.0), max(box[1], 0.0))
        _inside((row[col] for row in rows), wide, key)
    return controls


def parse_body(data: bytes, kind: str, ctx: WireContext) -> dict[str, Any]:
    """Check and parse the body of a payload of ``kind``; raises :class:`PayloadError`.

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
    if kind in ("hello", "ready", "stop"):
        _name(obj, "uav", [*ctx.names, WORLD])
    elif kind == "state":
        _name(obj, "uav", ctx.names)
        _int(obj, "step", 0, ctx.steps)
        obj["state"] = _state(obj.get("state"), "state", ctx)
        obj["applied"] = _controls(obj.get("applied"), (2,), "applied", ctx)
        alive = obj.get("alive")
        if not isinstance(alive, list) or not all(
            isinstance(n, str) and n in ctx.names for n in alive
        ):
            raise _fail("field", "alive must list known UAV names")
    elif kind == "plan":
        _parse_plan(obj, ctx)
    elif kind == "control":
        _parse_control(obj, ctx)
    else:
        raise _fail("kind", repr(kind)[:40])
    return obj


def _parse_plan(obj: dict[str, Any], ctx: WireContext) -> None:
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
                state=_state(m.get("state"), "state", ctx),
                controls=_controls(m.get("controls"), (ctx.horizon, 2), "controls", ctx),
            )
        )
    obj["messages"] = messages


def _counts(obj: Mapping[str, Any], key: str, names: Collection[str] | None = None) -> None:
    value = obj.get(key)
    if not isinstance(value, dict) or not all(
        isinstance(v, int) and not isinstance(v, bool) and v >= 0 and (names is None or k in names)
        for k, v in value.items()
    ):
        raise _fail("field", f"{key} must map names to integers >= 0")


def _parse_control(obj: dict[str, Any], ctx: WireContext) -> None:
    _name(obj, "uav", ctx.names)
    _int(obj, "step", 0, ctx.steps)
    # Out of the input box is clamped by the world; non-finite is refused here.
    obj["control"] = _floats(obj.get("control"), (2,), "control")
    plan = _floats(obj.get("plan"), (-1, 2), "plan")
    if plan.shape[0] > ctx.horizon:
        raise _fail("field", "plan longer than the horizon")
    obj["plan"] = plan
    # The plan the UAV broadcast this step (what the others hold of it): flown if its agent goes
    # down. Optional (an older agent sends none).
    if obj.get("broadcast") is not None:
        sent = _floats(obj.get("broadcast"), (-1, 2), "broadcast")
        if sent.shape[0] > ctx.horizon:
            raise _fail("field", "broadcast longer than the horizon")
        obj["broadcast"] = sent
    else:
        obj["broadcast"] = None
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
    _counts(obj, "counters")
    obj.setdefault("rejected", {})
    _counts(obj, "rejected", REASONS)


def _message(m: PlanMessage) -> dict[str, Any]:
    return {
        "sender": m.sender,
        "step": m.step,
        "state": m.state.tolist(),
        "controls": np.asarray(m.controls).tolist(),
    }


def plan_body(sender: str, step: int, messages: list[PlanMessage]) -> dict[str, Any]:
    """The body of the ``plan`` payload a UAV publishes in one exchange round."""
    return {"from": sender, "step": step, "messages": [_message(m) for m in messages]}


def header(run: str, kind: str, sender: str, seq: int) -> bytes:
    """The header bytes of a payload (without the newline that follows it)."""
    head = {"version": VERSION, "run": run, "kind": kind, "sender": sender, "seq": seq}
    return body_bytes(head)


def message_size(m: PlanMessage) -> int:
    """Bytes one message takes inside a ``plan`` payload."""
    return len(body_bytes(_message(m)))


def plan_payload_size(run: str, sender: str, step: int, sizes: list[int]) -> int:
    """Bytes of the signed ``plan`` payload of ``sender`` at ``step`` holding messages of
    :func:`message_size` ``sizes``, with a sequence number of 19 digits."""
    # JSON writes the step as str(step): the rest of an empty payload is the same at every step.
    head = _empty_plan_size(run, sender) + len(str(step))
    return head + sum(sizes) + max(len(sizes) - 1, 0)


@functools.lru_cache(maxsize=4096)
def _empty_plan_size(run: str, sender: str) -> int:
    """Bytes of a signed empty ``plan`` payload of ``sender``, less the digits of its step."""
    head = header(run, "plan", sender, NOMINAL_SEQ)
    return len(head) + 1 + len(body_bytes(plan_body(sender, 0, []))) - 1 + MAC_BYTES
