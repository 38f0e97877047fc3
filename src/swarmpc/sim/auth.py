"""Authenticated payloads of a networked run: the run key, signing, checking, rate limits.

Every process of a run holds the same secret key (:data:`KEY_BYTES` random bytes). The world
makes one per run (:func:`new_key`) and hands it to the agents it starts through an inherited
pipe (:func:`read_key_fd`); an agent started by hand reads it from a key file that only its
owner may read (:func:`read_key_file`, 64 hex digits, mode 0600). The key is never put on a
command line, in an environment variable, in the run folder or in a log.

:class:`Signer` frames a body as ``header \\n body MAC`` (:mod:`swarmpc.sim.payload`), with a
sequence number that strictly increases over everything its sender sends (nanoseconds of the
wall clock, one more than the last when the clock has not moved on, so a restarted agent goes
on above its earlier self). :class:`Verifier` checks, in this order: size, framing, header,
version, run, kind and sender against the key expression the payload came on, the MAC
(:func:`hmac.compare_digest`), the sequence number against the newest one accepted from that
sender on that key expression (replays and older payloads are refused), then the body's fields.
Each refusal raises :class:`~swarmpc.sim.payload.PayloadError` with its reason.
"""

from __future__ import annotations

import hmac
import json
import os
import secrets
import stat
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarmpc.errors import SwarmpcError
from swarmpc.sim.payload import (
    KINDS,
    MAC_BYTES,
    MAX_PAYLOAD_BYTES,
    VERSION,
    WORLD,
    PayloadError,
    WireContext,
    body_bytes,
    header,
    parse_body,
)

__all__ = [
    "KEY_BYTES",
    "KEY_FILE_RECIPE",
    "Opened",
    "RateLimit",
    "Signer",
    "Verifier",
    "new_key",
    "read_key_fd",
    "read_key_file",
]

KEY_BYTES = 32
MAX_HEADER_BYTES = 512
KEY_FILE_RECIPE = (
    "(umask 077; python3 -c 'import secrets; print(secrets.token_hex(32))' > swarmpc.key)"
)
# The body field that names the sender (or, for ``state``, the UAV of the key expression).
_BODY_NAME = {
    "state": "uav", "plan": "from", "control": "uav", "hello": "uav", "ready": "uav",
    "stop": "uav",
}  # fmt: skip


def new_key() -> bytes:
    """A fresh run key: :data:`KEY_BYTES` bytes from :mod:`secrets`."""
    return secrets.token_bytes(KEY_BYTES)


def _parse_key(text: bytes, where: str) -> bytes:
    try:
        key = bytes.fromhex(text.decode("ascii").strip())
    except (UnicodeDecodeError, ValueError):
        key = b""
    if len(key) != KEY_BYTES:
        raise SwarmpcError(
            f"{where}: expected {2 * KEY_BYTES} hex digits (a key made with {KEY_FILE_RECIPE})"
        )
    return key


def read_key_file(path: Path) -> bytes:
    """The key in ``path`` (64 hex digits); refused unless only its owner may read it."""
    where = f"--key-file {path}"
    try:
        with open(path, "rb") as handle:
            mode = os.fstat(handle.fileno()).st_mode
            if not stat.S_ISREG(mode):
                raise SwarmpcError(f"{where}: not a regular file")
            if mode & 0o077:
                raise SwarmpcError(
                    f"{where}: mode {stat.S_IMODE(mode):04o}, expected 0600 (readable by its "
                    f"owner only: chmod 600 {path})"
                )
            text = handle.read(1024)
    except OSError as exc:
        raise SwarmpcError(f"{where}: {exc.strerror or exc}") from None
    return _parse_key(text, where)


def read_key_fd(fd: int) -> bytes:
    """The key written (as hex) into the inherited pipe ``fd`` by the parent; closes ``fd``."""
    where = f"--key-fd {fd}"
    if fd < 0:
        raise SwarmpcError(f"{where}: expected a file descriptor number >= 0")
    try:
        with os.fdopen(fd, "rb") as handle:
            text = handle.read(1024)
    except OSError as exc:
        raise SwarmpcError(f"{where}: {exc.strerror or exc}") from None
    return _parse_key(text, where)


def _mac(key: bytes, data: bytes) -> bytes:
    return hmac.digest(key, data, "sha256")  # one-shot HMAC-SHA256 (OpenSSL's fast path)


class Signer:
    """Signs the payloads ``sender`` publishes in run ``run``.

    ``clock`` returns integers (default :func:`time.time_ns`); the sequence number is
    ``max(last + 1, clock())``.
    """

    def __init__(
        self, key: bytes, run: str, sender: str, clock: Callable[[], int] = time.time_ns
    ) -> None:
        self.key, self.run, self.sender, self.clock = key, run, sender, clock
        self.last = 0
        self._heads: dict[str, bytes] = {}  # kind → the header bytes up to the digits of seq

    def seal(self, kind: str, body: Mapping[str, Any]) -> bytes:
        """The signed payload of ``body``; raises ``PayloadError("oversized")`` past the bound."""
        self.last = max(self.last + 1, self.clock())
        head = self._heads.get(kind)
        if head is None:  # the header with seq 0, less its "0}": the same bytes as header()
            head = self._heads[kind] = header(self.run, kind, self.sender, 0)[:-2]
        data = b"%s%d}\n%s" % (head, self.last, body_bytes(body))
        if len(data) + MAC_BYTES > MAX_PAYLOAD_BYTES:
            raise PayloadError("oversized", f"{len(data) + MAC_BYTES} bytes > {MAX_PAYLOAD_BYTES}")
        return data + _mac(self.key, data)


@dataclass(frozen=True)
class Opened:
    """A checked payload: its ``kind``, ``sender``, sequence number and parsed ``body``."""

    kind: str
    sender: str
    seq: int
    body: dict[str, Any]


def _split_key(key_expr: str, ctx: WireContext) -> tuple[str, str | None]:
    """(kind, name or None) of ``swarmpc/<run>/<kind>[/<name>]``."""
    parts = key_expr.split("/")
    if len(parts) not in (3, 4) or parts[0] != "swarmpc":
        raise PayloadError("kind", f"key expression {key_expr[:60]!r}")
    if parts[1] != ctx.run:
        raise PayloadError("run", f"key expression of run {parts[1][:40]!r}")
    kind, name = parts[2], (parts[3] if len(parts) == 4 else None)
    if kind not in KINDS or (kind == "stop") != (name is None):
        raise PayloadError("kind", f"key expression {key_expr[:60]!r}")
    return kind, name


class Verifier:
    """Checks the payloads a process receives (see the module docstring).

    Parameters
    ----------
    key
        The run key.
    ctx
        Run id, UAV names and limits the bodies are checked against.
    """

    def __init__(self, key: bytes, ctx: WireContext) -> None:
        self.key, self.ctx = key, ctx
        self.newest: dict[tuple[str, str], int] = {}  # (sender, kind) → newest accepted seq

    def _header(self, head_bytes: bytes) -> dict[str, Any]:
        try:
            head = json.loads(head_bytes.decode("utf-8"))
        except (ValueError, RecursionError):
            raise PayloadError("json", "header") from None
        if not isinstance(head, dict):
            raise PayloadError("json", "header not an object")
        if head.get("version") != VERSION:
            raise PayloadError("version", repr(head.get("version"))[:40])
        if head.get("run") != self.ctx.run:
            raise PayloadError("run", repr(head.get("run"))[:40])
        seq = head.get("seq")
        if not isinstance(seq, int) or isinstance(seq, bool) or not 0 < seq < 2**63:
            raise PayloadError("field", "seq must be an integer in [1, 2**63)")
        return head

    def open(self, key_expr: str, data: bytes) -> Opened:
        """Check ``data`` received on ``key_expr``; raises :class:`PayloadError`."""
        if len(data) > MAX_PAYLOAD_BYTES:
            raise PayloadError("oversized", f"{len(data)} bytes")
        kind, name = _split_key(key_expr, self.ctx)
        data = bytes(data)
        cut = data.find(b"\n", 0, MAX_HEADER_BYTES)
        if cut < 0 or len(data) < cut + 1 + MAC_BYTES:
            raise PayloadError("frame", "no header or no MAC")
        head = self._header(data[:cut])
        if head.get("kind") != kind:
            raise PayloadError("kind", repr(head.get("kind"))[:40])
        sender = head.get("sender")
        want = WORLD if kind in ("state", "stop") else name
        uav_only = kind in ("plan", "control", "ready")
        if sender != want or (uav_only and sender not in self.ctx.names):
            raise PayloadError("sender", f"{str(sender)[:40]!r} on {key_expr[:60]!r}")
        signed, mac = data[:-MAC_BYTES], data[-MAC_BYTES:]
        if not hmac.compare_digest(_mac(self.key, signed), mac):
            raise PayloadError("mac", f"on {key_expr[:60]!r}")
        stream = (str(sender), kind)
        seq = head["seq"]
        if seq <= self.newest.get(stream, 0):
            raise PayloadError("replay", f"seq {seq} from {sender} not after the newest")
        self.newest[stream] = seq
        body = parse_body(signed[cut + 1 :], kind, self.ctx)
        expected = name if kind == "state" else sender
        if body.get(_BODY_NAME[kind]) != expected:
            raise PayloadError("sender", f"body names {str(body.get(_BODY_NAME[kind]))[:40]!r}")
        return Opened(kind, str(sender), seq, body)


class RateLimit:
    """At most ``per_second`` events per peer in any one-second window that starts with one.

    ``clock`` returns seconds (default :func:`time.monotonic`).
    """

    def __init__(self, per_second: int, clock: Callable[[], float] = time.monotonic) -> None:
        self.per_second, self.clock = per_second, clock
        self.windows: dict[str, tuple[float, int]] = {}

    def allow(self, peer: str) -> bool:
        """Whether one more event of ``peer`` is allowed now (counted when it is)."""
        now = self.clock()
        start, count = self.windows.get(peer, (now, 0))
        if now - start >= 1.0:
            start, count = now, 0
        if count >= self.per_second:
            return False
        self.windows[peer] = (start, count + 1)
        return True
