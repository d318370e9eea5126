"""The repository is self-contained: every reason it cites is a file in it, or a published source.

Fails on a reference to working notes kept outside the repository (the patterns below), to an
issue number, or to a path on one machine, and on a repository path cited in the code or the
docs that does not exist (a renamed module left behind in a docstring). Every reason belongs in
docs/, in our words, with its published source (docs/design.md).
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Files whose text is read: the code, the tests, the docs, the configuration.
TEXT_SUFFIXES = {".py", ".md", ".toml", ".sh", ".j2", ".css", ".txt", ".cfg", ".ini", ".yml", ".yaml", ""}

#: What must not appear, and why.
FORBIDDEN = {
    r"DESIGN\.md": "design notes outside the repository: give the reason in docs/design.md",
    r"(?<![\w/.-])research/\w|\bresearch §": "working notes outside the repository: cite the published source in docs/",
    r"\.\./shared": "a folder outside the repository",
    r"(?<![\w.-])/(?:work|home|root|Users|tmp)/\w": "a path on one machine",
    r"\b[Ii]ssues? #?\d+\b": "an issue number: say what the change is, in our words",
}

#: Top-level folders of our own code and docs, whose files a text may cite by repository-relative
#: path. (``scenes/`` and ``baselines/`` also name a user's own files in examples, such as
#: ``scenes/x.toml``, so they are not checked.)
CITED_ROOTS = ("compare", "docs", "tests", "benchmarks", "scripts", "examples", ".ci")
PATH_RE = re.compile(r"(?<![\w./-])((?:{})/[\w./-]*\w)".format("|".join(re.escape(r) for r in CITED_ROOTS)))


def _tracked() -> list[Path]:
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    files = [ROOT / p for p in out.decode().split("\0") if p]
    return [f for f in files if f.suffix in TEXT_SUFFIXES and f.is_file()
            and f.name not in (Path(__file__).name, ".gitignore")]


def _lines(path: Path):
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        return
    yield from enumerate(text.splitlines(), 1)


@pytest.fixture(scope="module")
def files() -> list[Path]:
    return _tracked()


def test_no_reference_outside_the_repository(files):
    found = []
    for f in files:
        for i, line in _lines(f):
            for pat, why in FORBIDDEN.items():
                if re.search(pat, line):
                    found.append(f"{f.relative_to(ROOT)}:{i}: {why}: {line.strip()[:120]}")
    assert not found, "\n".join(found)


def _exists(cited: str) -> bool:
    cited = cited.rstrip(".")
    if any(c in cited for c in "*<>{}"):
        return True                         # a pattern or a placeholder, not a file
    p = ROOT / cited
    if p.exists():
        return True
    # a dotted module path written with slashes and no suffix (compare/reference/cache)
    return p.with_suffix(".py").exists()


def test_every_cited_repository_path_exists(files):
    missing = []
    for f in files:
        for i, line in _lines(f):
            for m in PATH_RE.finditer(line):
                if not _exists(m.group(1)):
                    missing.append(f"{f.relative_to(ROOT)}:{i}: {m.group(1)}")
    assert not missing, "dangling references:\n" + "\n".join(missing)
