"""The stroke reference's MAC is the documented HMAC-SHA256 (secoc.py), whichever way it is computed."""
import hashlib
import hmac
import struct

from vehicle_dcc.bus.secoc import ACCEPTED, FORGED, ReferenceSigner, ReferenceVerifier, reference_mac
from vehicle_dcc.signals import StrokeReferenceSample


def test_one_shot_copied_and_verified_macs_are_the_formula_of_the_module_docstring():
    key = bytes(range(7, 39))
    for corner, (step, stroke, rate, acceleration, freshness) in (("l1", (5, 0.1, -0.2, 3.0, 9)),
                                                                    ("r12", (2**40, -0.0, 1e-310, -9e3, 2**63))):
        formula = hmac.new(key, b"vehicle_dcc/StrokeReference/v1" + corner.encode() + b"\0"
                           + struct.pack("<Q3dQ", step, stroke, rate, acceleration, freshness),
                           hashlib.sha256).digest()[:8]
        sample = StrokeReferenceSample(step, stroke, rate, acceleration)
        assert reference_mac(key, corner, sample, freshness) == formula
        assert ReferenceSigner(key, corner).mac(step, stroke, rate, acceleration, freshness) == formula
        verifier = ReferenceVerifier(key, corner)
        assert verifier.check_values(step, stroke, rate, acceleration, freshness, formula, step) == ACCEPTED
        assert verifier.check(sample, freshness + 1, bytes(8), step) == FORGED
