"""The README stays a front door: its examples run, it stays short, its links lead somewhere.

Every ```python block of README.md is executed, in order, each in a fresh namespace, from the
checkout's root (the examples load `missions/default.toml`); a block followed directly by a
```text block must print exactly that text. Every relative link in README.md, CHANGELOG.md and
docs/*.md must name a file that exists (and, for a `#anchor` into a Markdown file, a heading
that exists).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
MAX_README_LINES = 250

FENCE = re.compile(r"^```(\w*)\n(.*?)^```\n", re.S | re.M)
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")


def _python_blocks() -> list[tuple[int, str, str | None]]:
    """(line, code, expected output or None) for every ```python block, in order."""
    text = README.read_text(encoding="utf-8")
    fences = list(FENCE.finditer(text))
    blocks = []
    for i, fence in enumerate(fences):
        if fence.group(1) != "python":
            continue
        expected = None
        if i + 1 < len(fences):
            after = fences[i + 1]
            if after.group(1) == "text" and not text[fence.end():after.start()].strip():
                expected = after.group(2)
        blocks.append((text.count("\n", 0, fence.start()) + 2, fence.group(2), expected))
    return blocks


BLOCKS = _python_blocks()


def test_readme_has_the_three_examples():
    assert len(BLOCKS) >= 3, "README.md should show solve(), SwarmNode and CompanionCore in ```python blocks"


@pytest.mark.parametrize("line, code, expected", BLOCKS, ids=[f"README.md:{b[0]}" for b in BLOCKS])
def test_readme_example_runs(line, code, expected, monkeypatch, capsys):
    monkeypatch.chdir(ROOT)
    namespace = {"__name__": "__readme__"}
    exec(compile(code, f"README.md:{line}", "exec"), namespace)  # raises: the example rotted
    if expected is not None:
        assert capsys.readouterr().out == expected, f"README.md:{line} prints something else than the text below it"


def test_readme_is_short():
    lines = len(README.read_text(encoding="utf-8").splitlines())
    assert lines < MAX_README_LINES, f"README.md has {lines} lines; move detail to docs/"


def _headings(path: Path) -> set[str]:
    """GitHub's anchors for the headings of a Markdown file."""
    text = FENCE.sub("", path.read_text(encoding="utf-8"))
    anchors = set()
    for heading in re.findall(r"^#+\s+(.*)$", text, re.M):
        slug = re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")
        anchors.add(slug)
    return anchors


def _documents() -> list[Path]:
    return [README, ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").glob("*.md"))]


@pytest.mark.parametrize("doc", _documents(), ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_point_to_existing_files(doc):
    text = FENCE.sub("", doc.read_text(encoding="utf-8"))
    broken = []
    for target in LINK.findall(text):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # https:, mailto:, ...
            continue
        path_part, _, anchor = target.partition("#")
        path = (doc.parent / path_part).resolve() if path_part else doc
        if not path.exists():
            broken.append(f"{target} (no such file)")
        elif anchor and path.suffix == ".md" and anchor not in _headings(path):
            broken.append(f"{target} (no such heading)")
    assert not broken, f"{doc.relative_to(ROOT)}: broken links: {broken}"
