"""Wire codec of the networked agents: bit-exact round trips, hostile bodies dropped."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmpc.control.messages import PlanMessage
from swarmpc.sim.auth import Signer, Verifier
from swarmpc.sim.payload import (
    MAX_PAYLOAD_BYTES,
    DropCounter,
    PayloadError,
    WireContext,
    body_bytes,
    message_size,
    parse_body,
    plan_body,
    plan_payload_size,
)

KEY = bytes(range(32))
CTX = WireContext(run="r1", names=("uav1", "uav2", "uav3"), horizon=3, steps=100)
BOXED = WireContext(
    run="r1",
    names=("uav1", "uav2", "uav3"),
    horizon=3,
    steps=100,
    speed=(100.0, 200.0),
    accel=(-5.0, 5.0),
    yaw_rate=(-0.2, 0.2),
)


def _plan(**edit):
    body = {
        "from": "uav2",
        "step": 5,
        "messages": [
            {"sender": "uav1", "step": 5, "state": [1.0, 2.0, 0.1, 130.0], "controls": [[0, 0]] * 3}
        ],
    }
    body.update(edit)
    return json.dumps(body).encode()


def _message(**edit):
    msg = {"sender": "uav1", "step": 5, "state": [0.0, 0.0, 0.0, 130.0], "controls": [[0, 0]] * 3}
    msg.update(edit)
    return _plan(messages=[msg])


position = st.floats(-1e7, 1e7)
heading = st.floats(-1e6, 1e6)
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@settings(max_examples=60, deadline=None)
@given(
    st.tuples(position, position, heading, st.floats(100.0, 200.0)),
    st.lists(st.floats(-0.2, 0.2), min_size=6, max_size=6),
)
def test_plan_round_trip_is_bit_exact(state, controls):
    msg = PlanMessage("uav2", 5, np.array(state), np.array(controls).reshape(3, 2))
    data = Signer(KEY, "r1", "uav2").seal("plan", plan_body("uav2", 5, [msg]))
    obj = Verifier(KEY, BOXED).open("swarmpc/r1/plan/uav2", data).body
    back = obj["messages"][0]
    assert back.sender == "uav2" and back.step == 5
    assert back.state.tobytes() == msg.state.tobytes()
    assert back.controls.tobytes() == msg.controls.tobytes()


# Bodies that fail the field checks (reason in the key's first word where it matters).
HOSTILE = {
    "oversized": b"[" + b" " * MAX_PAYLOAD_BYTES + b"]",
    "not json": b"\x00\x01garbage",
    "bad utf-8": b'{"a": "\xff\xfe"}',
    "deep nesting": b"[" * 50_000 + b"]" * 50_000,
    "not an object": b"[1, 2, 3]",
    "unknown relay": _plan(**{"from": "intruder"}),
    "bool step": _plan(step=True),
    "negative step": _plan(step=-1),
    "step past the run": _plan(step=10**30),
    "messages not a list": _plan(messages={"a": 1}),
    "too many messages": _plan(messages=[{}] * 4),
    "unknown sender": _message(sender="x"),
    "message from the future": _message(step=6),
    "short state": _message(state=[0] * 3),
    "string in state": _message(state=["0"] * 4),
    "wrong horizon": _message(controls=[[0, 0]] * 9),
    "ragged controls": _message(controls=[[0], [0, 0], 1]),
    "number: NaN state": _message(state=[0, 0, 0, float("nan")]),
    "number: 1e308 position": _message(state=[1e308, 0, 0, 130.0]),
    "number: far position": _message(state=[0, -2e7, 0, 130.0]),
    "number: heading": _message(state=[0, 0, 1e300, 130.0]),
    "number: infinite control": _message(controls=[[float("inf"), 0]] * 3),
}


@pytest.mark.parametrize("name", sorted(HOSTILE))
def test_hostile_body_raises_payload_error_only(name):
    with pytest.raises(PayloadError) as info:
        parse_body(HOSTILE[name], "plan", CTX)
    counter = DropCounter()
    counter.add(info.value)
    assert counter.total == 1 and info.value.reason
    if name.startswith("number"):
        assert info.value.reason == "number"


@pytest.mark.parametrize(
    "state",
    [[0, 0, 0, 99.0], [0, 0, 0, 1e308], [0, 0, 0, 250.0]],
)
def test_speed_outside_the_box_is_out_of_range(state):
    with pytest.raises(PayloadError) as info:
        parse_body(_message(state=state), "plan", BOXED)
    assert info.value.reason == "number"


def test_plan_controls_must_lie_in_the_input_box_or_be_zero():
    assert parse_body(_message(controls=[[5, -0.2], [0, 0], [-5, 0.2]]), "plan", BOXED)
    for bad in ([[5.01, 0]] * 3, [[0, 0.3]] * 3, [[1e308, 1e308]] * 3):
        with pytest.raises(PayloadError, match="number"):
            parse_body(_message(controls=bad), "plan", BOXED)


def _state_body(**edit):
    body = {"uav": "uav2", "step": 3, "state": [0.0, 0.0, 0.0, 130.0], "applied": [0.0, 0.0]}
    body["alive"] = ["uav1", "uav2"]
    body.update(edit)
    return body_bytes(body)


def test_state_from_the_world_is_bounds_checked():
    assert parse_body(_state_body(), "state", BOXED)["state"].tolist() == [0.0, 0.0, 0.0, 130.0]
    for edit in (
        {"state": [1e300, 0.0, 0.0, 130.0]},
        {"state": [0.0, 0.0, 0.0, 1e300]},
        {"applied": [1e308, 1e308]},
        {"applied": [0.0, float("-inf")]},
    ):
        with pytest.raises(PayloadError, match="number"):
            parse_body(_state_body(**edit), "state", BOXED)
    with pytest.raises(PayloadError, match="field"):
        parse_body(_state_body(step=1500), "state", BOXED)


def _control_body(**edit):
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
        "rejected": {"mac": 2},
    }
    body.update(edit)
    return body_bytes(body)


def test_control_payload_checks_its_fields():
    obj = parse_body(_control_body(), "control", CTX)
    assert obj["plan"].shape == (2, 2) and obj["trace"].tolist() == [3.0, 2.0, 1.5]
    assert obj["rejected"] == {"mac": 2}
    for edit in (
        {"solved": 1},
        {"bits": 256},
        {"plan": [[0, 0]] * 4},
        {"counters": {"x": -1}},
        {"rejected": {"made-up reason": 1}},
        {"rejected": {"mac": -1}},
        {"control": [1e308, float("nan")]},
    ):
        with pytest.raises(PayloadError):
            parse_body(_control_body(**edit), "control", CTX)


def test_seal_refuses_an_oversized_payload():
    with pytest.raises(PayloadError, match="oversized"):
        Signer(KEY, "r1", "uav1").seal("hello", {"uav": "x" * MAX_PAYLOAD_BYTES})


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(finite, finite), min_size=0, max_size=3), st.integers(0, 10**7))
def test_payload_size_from_message_sizes_is_exact(values, step):
    msgs = [
        PlanMessage(n, 4, np.array([a, b, 0.5, 130.0]), np.full((3, 2), a))
        for n, (a, b) in zip(("uav1", "uav2", "uav3"), values, strict=False)
    ]
    sizes = [message_size(m) for m in msgs]
    signer = Signer(KEY, "r1", "uav2")  # a sequence number of 19 digits, as time.time_ns()
    want = len(signer.seal("plan", plan_body("uav2", step, msgs)))
    assert plan_payload_size("r1", "uav2", step, sizes) == want


@settings(max_examples=200, deadline=None)
@given(
    st.text(min_size=1, max_size=12),
    st.integers(0, 10**12),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=4, max_size=4),
    st.lists(st.tuples(st.floats(allow_nan=True, allow_infinity=True), finite), max_size=6),
)
def test_message_size_is_the_length_of_its_encoding(sender, step, state, controls):
    # The same bytes as the JSON body, for any name (quotes, escapes, non-ASCII), step, and
    # floats (tiny, huge, -0.0, NaN and infinities).
    m = PlanMessage(sender, step, np.array(state), np.array(controls).reshape(-1, 2))
    body = {"sender": sender, "step": step, "state": m.state.tolist(),
            "controls": m.controls.tolist()}  # fmt: skip
    assert message_size(m) == len(json.dumps(body, separators=(",", ":")).encode())
