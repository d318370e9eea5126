"""``--require``: a missing part is a skip on a developer's machine and a failure in CI."""

from __future__ import annotations

from types import SimpleNamespace

import pytest
from conftest import PARTS, Parts


@pytest.mark.parametrize("part", list(PARTS))
def test_missing_part_skips_unless_required(part):
    with pytest.raises(pytest.skip.Exception, match=f"{part} unavailable: gone"):
        Parts(SimpleNamespace(required_parts=frozenset())).missing(part, "gone")
    with pytest.raises(pytest.fail.Exception, match="required part missing"):
        Parts(SimpleNamespace(required_parts=frozenset({part}))).missing(part, "gone")


def test_unknown_part_is_a_usage_error():
    import subprocess
    import sys
    from pathlib import Path
    r = subprocess.run([sys.executable, "-m", "pytest", "--require=gl,nope", "--collect-only", "-q",
                        "tests/test_require_parts.py"], cwd=Path(__file__).resolve().parents[1],
                       capture_output=True, text=True, timeout=120, check=False)
    assert r.returncode == 4 and "unknown part(s) ['nope']" in r.stderr
