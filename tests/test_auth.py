"""Signed payloads: the run key, the checks of a receiver and their reasons, rate limits."""

import os

import pytest

from swarmpc.errors import SwarmpcError
from swarmpc.sim.auth import (
    KEY_BYTES,
    RateLimit,
    Signer,
    Verifier,
    new_key,
    read_key_fd,
    read_key_file,
)
from swarmpc.sim.payload import MAC_BYTES, PayloadError, WireContext

KEY = bytes(range(32))
CTX = WireContext(run="r1", names=("uav1", "uav2", "uav3"), horizon=3, steps=100)
HELLO = {"uav": "uav1", "ask": True}


def _reason(data, key_expr="swarmpc/r1/hello/uav1", verifier=None):
    with pytest.raises(PayloadError) as info:
        (verifier or Verifier(KEY, CTX)).open(key_expr, data)
    return info.value.reason


def test_new_keys_are_random_32_bytes():
    a, b = new_key(), new_key()
    assert len(a) == KEY_BYTES == 32 and a != b


def test_key_file_is_refused_unless_only_its_owner_may_read_it(tmp_path):
    path = tmp_path / "run.key"
    path.write_text(KEY.hex() + "\n")
    for mode in (0o644, 0o640, 0o604, 0o660):
        path.chmod(mode)
        with pytest.raises(SwarmpcError, match="expected 0600"):
            read_key_file(path)
    path.chmod(0o600)
    assert read_key_file(path) == KEY
    path.write_text("00" * 31)
    with pytest.raises(SwarmpcError, match="64 hex digits"):
        read_key_file(path)
    with pytest.raises(SwarmpcError, match="--key-file"):
        read_key_file(tmp_path / "missing.key")


def test_key_is_read_from_an_inherited_pipe():
    read, write = os.pipe()
    os.write(write, KEY.hex().encode())
    os.close(write)
    assert read_key_fd(read) == KEY
    with pytest.raises(OSError):
        os.fstat(read)  # closed after reading
    for bad in (-1, 10_000):
        with pytest.raises(SwarmpcError, match=f"--key-fd {bad}"):
            read_key_fd(bad)


def test_sequence_numbers_increase_strictly_and_survive_a_restart():
    clock = iter([100, 100, 90, 500]).__next__
    signer = Signer(KEY, "r1", "uav1", clock=clock)
    seqs = [signer.seal("hello", HELLO) and signer.last for _ in range(4)]
    assert seqs == [100, 101, 102, 500]
    verifier = Verifier(KEY, CTX)
    old = Signer(KEY, "r1", "uav1")
    first = old.seal("hello", HELLO)
    verifier.open("swarmpc/r1/hello/uav1", first)
    restarted = Signer(KEY, "r1", "uav1")  # a new process: its clock has moved on
    assert verifier.open("swarmpc/r1/hello/uav1", restarted.seal("hello", HELLO)).sender == "uav1"


def test_a_valid_payload_opens_and_its_replay_is_refused():
    data = Signer(KEY, "r1", "uav1").seal("hello", HELLO)
    verifier = Verifier(KEY, CTX)
    opened = verifier.open("swarmpc/r1/hello/uav1", data)
    assert (opened.kind, opened.sender, opened.body["ask"]) == ("hello", "uav1", True)
    assert _reason(data, verifier=verifier) == "replay"


def test_an_older_sequence_is_refused_a_newer_one_on_another_key_is_not():
    signer = Signer(KEY, "r1", "uav1")
    older = signer.seal("hello", HELLO)
    newer = signer.seal("hello", HELLO)
    ready = signer.seal("ready", {"uav": "uav1", "threads": 1})
    verifier = Verifier(KEY, CTX)
    verifier.open("swarmpc/r1/hello/uav1", newer)
    assert _reason(older, verifier=verifier) == "replay"
    assert verifier.open("swarmpc/r1/ready/uav1", ready).kind == "ready"


def test_every_reason_of_refusal():
    good = Signer(KEY, "r1", "uav1").seal("hello", HELLO)
    flipped = bytearray(good)
    flipped[good.index(b"true")] = ord("T")  # body changed after signing
    cases = {
        "oversized": (b"x" * (64 * 1024 + 1), "swarmpc/r1/hello/uav1"),
        "frame": (b'{"version":2}', "swarmpc/r1/hello/uav1"),
        "json": (b"\xff\xfe\n{}" + b"m" * MAC_BYTES, "swarmpc/r1/hello/uav1"),
        "version": (good.replace(b'"version":2', b'"version":1'), "swarmpc/r1/hello/uav1"),
        "run": (Signer(KEY, "r2", "uav1").seal("hello", HELLO), "swarmpc/r1/hello/uav1"),
        "kind": (good, "swarmpc/r1/ready/uav1"),
        "sender": (good, "swarmpc/r1/hello/uav2"),
        "mac": (bytes(flipped), "swarmpc/r1/hello/uav1"),
    }
    for reason, (data, key_expr) in cases.items():
        assert _reason(data, key_expr) == reason, reason
    other_key = Signer(new_key(), "r1", "uav1").seal("hello", HELLO)
    assert _reason(other_key) == "mac"
    truncated = good[:-1]
    assert _reason(truncated) == "mac"
    assert _reason(good, "swarmpc/r2/hello/uav1") == "run"


def test_stop_and_state_are_obeyed_only_from_the_world():
    forged = Signer(KEY, "r1", "uav2").seal("stop", {"uav": "uav2"})
    assert _reason(forged, "swarmpc/r1/stop") == "sender"
    claims = Signer(KEY, "r1", "uav2").seal("stop", {"uav": "world"})
    assert _reason(claims, "swarmpc/r1/stop") == "sender"  # the header names uav2
    unkeyed = Signer(new_key(), "r1", "world").seal("stop", {"uav": "world"})
    assert _reason(unkeyed, "swarmpc/r1/stop") == "mac"
    stop = Signer(KEY, "r1", "world").seal("stop", {"uav": "world"})
    assert Verifier(KEY, CTX).open("swarmpc/r1/stop", stop).sender == "world"
    body = {"uav": "uav2", "step": 1, "state": [0, 0, 0, 130.0], "applied": [0, 0], "alive": []}
    by_agent = Signer(KEY, "r1", "uav1").seal("state", body)
    assert _reason(by_agent, "swarmpc/r1/state/uav2") == "sender"
    for_other = Signer(KEY, "r1", "world").seal("state", {**body, "uav": "uav3"})
    assert _reason(for_other, "swarmpc/r1/state/uav2") == "sender"  # body names another UAV


def test_a_plan_relayed_under_another_name_is_refused():
    body = {"from": "uav1", "step": 1, "messages": []}
    data = Signer(KEY, "r1", "uav3").seal("plan", body)  # header uav3, body uav1
    assert _reason(data, "swarmpc/r1/plan/uav3") == "sender"


def test_rate_limit_per_peer_and_per_second():
    now = [0.0]
    limit = RateLimit(3, clock=lambda: now[0])
    assert [limit.allow("uav1") for _ in range(5)] == [True, True, True, False, False]
    assert limit.allow("uav2")
    now[0] = 0.99
    assert not limit.allow("uav1")
    now[0] = 1.0
    assert limit.allow("uav1")
