"""The API page documents every public name (the Sphinx build itself runs in .ci/run)."""

from __future__ import annotations

import re
from pathlib import Path

import taskqp as tq

API = Path(__file__).resolve().parents[1] / "docs" / "api.rst"


def test_api_page_lists_every_public_name() -> None:
    text = API.read_text()
    documented = set(re.findall(r"^\.\. (?:auto\w+|data|module)::\s+([\w.]+)", text, re.M))
    documented |= {name.rsplit(".", 1)[-1] for name in documented}
    missing = [n for n in tq.__all__ if n not in documented]
    assert not missing, f"add these public names to docs/api.rst: {missing}"
