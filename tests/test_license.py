"""The package says its licence and ships its text (sdist and wheel take ``license-files``)."""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: SHA-256 of the Apache License 2.0 as the ASF publishes it (LICENSE-2.0.txt).
APACHE_2_SHA256 = "cfc7749b96f63bd31c3c42b5c471bf756814053e847c10f3eb003417bc523d30"
COPYRIGHT = "   Copyright 2026 The taskqp developers"
PLACEHOLDER = "   Copyright [yyyy] [name of copyright owner]"


def test_license_ships_with_the_package():
    """LICENSE is the Apache-2.0 text the metadata names, and pyproject ships it."""
    text = (ROOT / "LICENSE").read_text()
    # The full text with its appendix, word for word, our copyright line in the
    # appendix's placeholder: nothing else differs from the published licence.
    assert text.count(COPYRIGHT + "\n") == 1
    published = text.replace(COPYRIGHT + "\n", PLACEHOLDER + "\n")
    assert hashlib.sha256(published.encode()).hexdigest() == APACHE_2_SHA256
    # the [project] table, up to the next table (tomllib is not in Python 3.10)
    pyproject = (ROOT / "pyproject.toml").read_text()
    project = re.search(r"^\[project\]\n(.*?)^\[", pyproject, re.M | re.S)
    assert project is not None
    assert re.search(r'^license = "Apache-2.0"$', project[1], re.M)
    assert re.search(r'^license-files = \["LICENSE"\]$', project[1], re.M)
    assert "License: Apache-2.0" in (ROOT / "README.md").read_text()
