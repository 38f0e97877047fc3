"""Wire codec of the networked agents: bit-exact round trips, hostile payloads dropped."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmpc.control.messages import PlanMessage
from swarmpc.sim.payload import (
    MAX_PAYLOAD_BYTES,
    VERSION,
    DropCounter,
    PayloadError,
    WireContext,
    decode,
    encode,
    plan_payload,
)

CTX = WireContext(run="r1", names=("uav1", "uav2", "uav3"), horizon=3, steps=100)


def _plan(**edit):
    body = {
        "version": VERSION,
        "run": "r1",
        "kind": "plan",
        "from": "uav2",
        "step": 5,
        "messages": [
            {"sender": "uav1", "step": 5, "state": [1.0, 2.0, 0.1, 130.0], "controls": [[0, 0]] * 3}
        ],
    }
    body.update(edit)
    return json.dumps(body).encode()


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@settings(max_examples=60, deadline=None)
@given(st.lists(finite, min_size=4, max_size=4), st.lists(finite, min_size=6, max_size=6))
def test_plan_round_trip_is_bit_exact(state, controls):
    msg = PlanMessage("uav1", 5, np.array(state), np.array(controls).reshape(3, 2))
    obj = decode(plan_payload("r1", "uav2", 5, [msg]), "plan", CTX)
    back = obj["messages"][0]
    assert back.sender == "uav1" and back.step == 5
    assert back.state.tobytes() == msg.state.tobytes()
    assert back.controls.tobytes() == msg.controls.tobytes()


HOSTILE = {
    "oversized": b"[" + b" " * MAX_PAYLOAD_BYTES + b"]",
    "not json": b"\x00\x01garbage",
    "bad utf-8": b'{"a": "\xff\xfe"}',
    "deep nesting": b"[" * 50_000 + b"]" * 50_000,
    "not an object": b"[1, 2, 3]",
    "old version": _plan(version=0),
    "version as string": _plan(version="1"),
    "foreign run": _plan(run="other"),
    "wrong kind": _plan(kind="control"),
    "unknown relay": _plan(**{"from": "intruder"}),
    "bool step": _plan(step=True),
    "negative step": _plan(step=-1),
    "step past the run": _plan(step=10**30),
    "messages not a list": _plan(messages={"a": 1}),
    "too many messages": _plan(messages=[{}] * 4),
    "unknown sender": _plan(
        messages=[{"sender": "x", "step": 5, "state": [0] * 4, "controls": [[0, 0]] * 3}]
    ),
    "message from the future": _plan(
        messages=[{"sender": "uav1", "step": 6, "state": [0] * 4, "controls": [[0, 0]] * 3}]
    ),
    "short state": _plan(
        messages=[{"sender": "uav1", "step": 5, "state": [0] * 3, "controls": [[0, 0]] * 3}]
    ),
    "string in state": _plan(
        messages=[{"sender": "uav1", "step": 5, "state": ["0"] * 4, "controls": [[0, 0]] * 3}]
    ),
    "wrong horizon": _plan(
        messages=[{"sender": "uav1", "step": 5, "state": [0] * 4, "controls": [[0, 0]] * 9}]
    ),
    "ragged controls": _plan(
        messages=[{"sender": "uav1", "step": 5, "state": [0] * 4, "controls": [[0], [0, 0], 1]}]
    ),
}


@pytest.mark.parametrize("name", sorted(HOSTILE))
def test_hostile_payload_raises_payload_error_only(name):
    with pytest.raises(PayloadError) as info:
        decode(HOSTILE[name], "plan", CTX)
    counter = DropCounter()
    counter.add(info.value)
    assert counter.total == 1 and info.value.reason


def test_nan_in_state_is_rejected():
    data = _plan().replace(b"130.0", b"NaN")
    with pytest.raises(PayloadError, match="finite"):
        decode(data, "plan", CTX)


def test_control_payload_checks_its_fields():
    body = {
        "uav": "uav1",
        "step": 3,
        "control": [0.5, -0.01],
        "plan": [[0.5, -0.01], [0.0, 0.0]],
        "solved": True,
        "bits": 3,
        "cost": 1.5,
        "solve_time_s": 0.01,
        "evaluations": 900,
        "trace": [3.0, 2.0, 1.5],
        "counters": {"sent": 1},
    }
    obj = decode(encode("control", "r1", body), "control", CTX)
    assert obj["plan"].shape == (2, 2) and obj["trace"].tolist() == [3.0, 2.0, 1.5]
    for edit in ({"solved": 1}, {"bits": 256}, {"plan": [[0, 0]] * 4}, {"counters": {"x": -1}}):
        with pytest.raises(PayloadError):
            decode(encode("control", "r1", {**body, **edit}), "control", CTX)


def test_encode_refuses_an_oversized_payload():
    with pytest.raises(PayloadError, match="oversized"):
        encode("hello", "r1", {"uav": "x" * MAX_PAYLOAD_BYTES})


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(finite, finite), min_size=0, max_size=3), st.integers(0, 10**7))
def test_payload_size_from_message_sizes_is_exact(values, step):
    from swarmpc.sim.payload import message_size, plan_payload_size

    msgs = [
        PlanMessage(n, 4, np.array([a, b, 0.5, 130.0]), np.full((3, 2), a))
        for n, (a, b) in zip(("uav1", "uav2", "uav3"), values, strict=False)
    ]
    sizes = [message_size(m) for m in msgs]
    want = len(plan_payload("r1", "uav2", step, msgs))
    assert plan_payload_size("r1", "uav2", step, sizes) == want
