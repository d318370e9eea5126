"""The package's public face: exported names that IDEs see, the console script and ``--version``."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import compare


def test_every_exported_name_resolves_and_is_listed_by_dir():
    listed = dir(compare)
    for name in compare.__all__:
        assert name in listed, name
        assert getattr(compare, name) is not None, name


def test_unknown_attribute_is_an_attribute_error():
    try:
        compare.no_such_name  # noqa: B018
    except AttributeError as exc:
        assert "no_such_name" in str(exc)
    else:
        raise AssertionError("compare.no_such_name resolved")


def test_version_from_the_module_and_from_the_console_script():
    out = subprocess.run([sys.executable, "-m", "compare", "--version"], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == f"compare {compare.__version__}"
    # the console script installed by pyproject.toml's [project.scripts], next to this interpreter
    script = Path(sys.executable).with_name("compare-shading")
    exe = str(script) if script.exists() else shutil.which("compare-shading")
    assert exe, "the compare-shading console script is not installed (pip install -e .)"
    out = subprocess.run([exe, "--version"], capture_output=True, text=True, check=True).stdout
    assert out.strip() == f"compare {compare.__version__}"
