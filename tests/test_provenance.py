"""The source fingerprint benchmarks print beside their figures."""

import re

from stepstone.provenance import source_fingerprint


def test_fingerprint_is_short_hex_and_stable() -> None:
    first = source_fingerprint()
    assert re.fullmatch(r"[0-9a-f]{12}", first)
    assert source_fingerprint() == first
