"""docs/drivers.md's Python excerpts are the examples' code, line for line."""

import re

from conftest import REPO

DRIVERS_MD = REPO / "docs" / "drivers.md"


def test_every_excerpt_is_in_its_example():
    text = DRIVERS_MD.read_text()
    excerpts = re.findall(r"<!-- excerpt of (\S+) .*?-->\n```python\n(.*?)```", text, re.S)
    assert len(excerpts) >= 2
    for path, code in excerpts:
        source = (REPO / path).read_text()
        assert code in source, f"docs/drivers.md's excerpt of {path} is not in it:\n{code}"
