"""Authentication of control messages that cross the shared vehicle bus, in the style of AUTOSAR SecOC.

Fast DDS in these wheels has no DDS Security, so the centralized scheme's stroke references (the
only control-critical messages between ECUs) carry a freshness value and a truncated MAC:

    MAC = HMAC-SHA256(key, "vehicle_dcc/StrokeReference/v1" | corner | step | stroke | stroke_rate |
                      stroke_acceleration | freshness)[:MAC_BYTES]

with the floats packed as IEEE-754 float64 (exactly what the message carries). The key is made
fresh for every run by the orchestrator and handed to the sender and the receivers through the
environment (``VEHICLE_DCC_SECOC_KEY``, hex), never through ROS parameters, which any node on the
graph can read. A receiver rejects a message whose MAC does not verify (forged), whose freshness
is not greater than the last accepted one (replayed), or (stale) whose step is ahead of the
newest measurement step, or whose application step lies more than ``max_age_steps`` behind it.
The application step is the reference's own step plus ``latency_steps``: with the CAN timing of
the centralized path (``mpid.reference_latency_steps``, docs/controllers.md) the references
computed from step k's IMU carry step k and are applied at step k + 1, so in lockstep the
reference tagged k arrives while the corner's newest measurement is step k or k + 1 and is
accepted; one that comes after the corner has answered k + 1 without it, and later, is stale.
With ``latency_steps`` 0 the rule is the same-step rule of before. Truncation to 8 bytes follows
SecOC practice on classic CAN, where a frame holds 8 bytes in all.
"""
from __future__ import annotations

import hashlib
import hmac
import os
import secrets
import struct
from dataclasses import dataclass, field

from ..errors import ConfigError
from ..signals import StrokeReferenceSample

MAC_BYTES = 8
KEY_ENV = "VEHICLE_DCC_SECOC_KEY"
_DOMAIN = b"vehicle_dcc/StrokeReference/v1"
_PAYLOAD = struct.Struct("<Q3dQ")

ACCEPTED = "accepted"
FORGED = "forged"
REPLAYED = "replayed"
STALE = "stale"


def new_run_key() -> bytes:
    return secrets.token_bytes(32)


def key_from_environment(env: dict[str, str] | None = None) -> bytes | None:
    """The run's key from ``VEHICLE_DCC_SECOC_KEY`` (hex), or None when authentication is off."""
    text = (os.environ if env is None else env).get(KEY_ENV, "")
    if not text:
        return None
    try:
        key = bytes.fromhex(text)
    except ValueError:
        raise ConfigError(f"{KEY_ENV} is not a hexadecimal key") from None
    if len(key) < 16:
        raise ConfigError(f"{KEY_ENV} holds {len(key)} bytes: a key needs at least 16")
    return key


def _mac_prefix(corner: str) -> bytes:
    return _DOMAIN + corner.encode() + b"\0"


def _mac(key: bytes, prefix: bytes, step: int, stroke: float, rate: float, acceleration: float,
         freshness: int) -> bytes:
    # hmac.digest: OpenSSL's one-shot HMAC, the same bytes as hmac.new(...).digest() without the
    # Python HMAC object (about 2 us against 8 us here; the M-PID node signs six a step, a corner checks one).
    return hmac.digest(key, prefix + _PAYLOAD.pack(step, stroke, rate, acceleration, freshness),
                       "sha256")[:MAC_BYTES]


def reference_mac(key: bytes, corner: str, reference: StrokeReferenceSample, freshness: int) -> bytes:
    return _mac(key, _mac_prefix(corner), reference.step, reference.stroke_m, reference.stroke_rate_m_s,
                reference.stroke_acceleration_m_s2, freshness)


class ReferenceSigner:
    """:func:`reference_mac` of one corner's references, for whoever signs or checks one every step.

    The HMAC state after the key and the fixed prefix (domain, corner) is computed once and copied per
    message, which gives the same digest as hashing the whole message afresh (HMAC is a hash over the
    concatenation), at about half the cost: the key's two pad blocks are not hashed again each time."""

    def __init__(self, key: bytes, corner: str) -> None:
        self._prefix = hmac.new(key, _mac_prefix(corner), hashlib.sha256)

    def mac(self, step: int, stroke_m: float, stroke_rate_m_s: float, stroke_acceleration_m_s2: float,
            freshness: int) -> bytes:
        h = self._prefix.copy()
        h.update(_PAYLOAD.pack(step, stroke_m, stroke_rate_m_s, stroke_acceleration_m_s2, freshness))
        return h.digest()[:MAC_BYTES]


@dataclass
class ReferenceVerifier:
    """The receiving corner's check of every stroke reference; counts what it rejected and why."""

    key: bytes
    corner: str
    max_age_steps: int = 1
    latency_steps: int = 0  # steps between a reference's own step and the step that applies it
    last_freshness: int = -1
    counts: dict[str, int] = field(default_factory=lambda: {ACCEPTED: 0, FORGED: 0, REPLAYED: 0, STALE: 0})

    def __post_init__(self) -> None:
        self._signer = ReferenceSigner(self.key, self.corner)  # the sender's keyed state: one MAC path

    def check(self, reference: StrokeReferenceSample, freshness: int, mac: bytes, measurement_step: int) -> str:
        """ACCEPTED, or why not. A rejected message leaves the freshness state untouched."""
        return self.check_values(reference.step, reference.stroke_m, reference.stroke_rate_m_s,
                                 reference.stroke_acceleration_m_s2, freshness, mac, measurement_step)

    def check_values(self, step: int, stroke: float, rate: float, acceleration: float, freshness: int, mac: bytes,
                     measurement_step: int) -> str:
        """:meth:`check` on the reference's plain fields (a corner reads them from the raw sample)."""
        if len(mac) != MAC_BYTES or not hmac.compare_digest(
                self._signer.mac(step, stroke, rate, acceleration, freshness), bytes(mac)):
            verdict = FORGED
        elif freshness <= self.last_freshness:
            verdict = REPLAYED
        elif step + self.latency_steps + self.max_age_steps < measurement_step or step > measurement_step:
            verdict = STALE
        else:
            verdict = ACCEPTED
            self.last_freshness = freshness
        self.counts[verdict] += 1
        return verdict
