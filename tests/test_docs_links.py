"""Every relative link in README.md and docs/*.md (and docs/gallery/*.md) resolves to a
file or folder of the repository, and every ``#fragment`` to a heading of its target.

A link is ``[text](target)``, ``![alt](target)`` or an HTML ``src=``/``href=``
attribute outside code (fenced blocks and inline code spans are skipped).  Absolute
URLs (``https:``, ``mailto:``) are not checked.  A relative target must stay inside the
repository: the README must not need files a user of a clone does not have.  Headings
become anchors as GitHub makes them (lower case; characters other than letters, digits,
spaces, ``-`` and ``_`` dropped; spaces to ``-``; ``-1``, ``-2`` … for repeats).
"""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = sorted([ROOT / "README.md", *(ROOT / "docs").glob("*.md"),
               *(ROOT / "docs" / "gallery").glob("*.md")])

_FENCE = re.compile(r"^(```|~~~).*?^\1[ \t]*$", re.MULTILINE | re.DOTALL)
_INDENTED_CODE = re.compile(r"(?:^(?: {4}|\t).*\n?)+", re.MULTILINE)
_CODE_SPAN = re.compile(r"(`+)(?!`).*?(?<!`)\1(?!`)", re.DOTALL)
_MD_LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_HTML_LINK = re.compile(r"""\b(?:src|href)\s*=\s*["']([^"']+)["']""", re.IGNORECASE)
_HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$", re.MULTILINE)


def strip_code(text: str) -> str:
    """The text without fenced blocks, indented code blocks and inline code spans."""
    text = _FENCE.sub("", text)
    text = _INDENTED_CODE.sub("", text)
    return _CODE_SPAN.sub("", text)


def links(text: str) -> list[str]:
    """Every link target in the markdown ``text`` outside code, in order."""
    prose = strip_code(text)
    return _MD_LINK.findall(prose) + _HTML_LINK.findall(prose)


def slug(heading: str) -> str:
    """GitHub's anchor for a heading's text (before the -1, -2 of repeats)."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)     # a link: its text
    text = text.replace("`", "").strip().lower()
    text = "".join(c for c in text if c.isalnum() or c in " -_")
    return text.replace(" ", "-")


def anchors(text: str) -> set[str]:
    """The anchors of every heading of the markdown ``text``."""
    seen: dict[str, int] = {}
    out = set()
    for _, heading in _HEADING.findall(_FENCE.sub("", text)):
        base = slug(heading)
        n = seen.get(base, 0)
        out.add(base if n == 0 else f"{base}-{n}")
        seen[base] = n + 1
    return out


def test_the_helpers():
    """References worked out by hand from GitHub's rules."""
    assert slug("`probe --pixel`: why does this pixel have this colour?") == \
        "probe---pixel-why-does-this-pixel-have-this-colour"
    assert slug("Classic VRML encoding (.x3dv, .wrl)") == "classic-vrml-encoding-x3dv-wrl"
    assert anchors("# A\n## A\n```\n# not a heading\n```\n## B c\n") == {"a", "a-1", "b-c"}
    text = "[x](a.md) `[y](b.md)` ![i](p/i.png)\n```\n[z](c.md)\n```\n<img src=\"q.png\">"
    assert links(text) == ["a.md", "p/i.png", "q.png"]


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_relative_links_resolve(doc: Path):
    text = doc.read_text(encoding="utf-8")
    bad = []
    for target in links(text):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.IGNORECASE):         # https:, mailto:, …
            continue
        path_part, _, fragment = target.partition("#")
        path = (doc.parent / path_part).resolve() if path_part else doc
        if not path.is_relative_to(ROOT):
            bad.append(f"{target}: outside the repository")
            continue
        if not path.exists():
            bad.append(f"{target}: no such file {path.relative_to(ROOT)}")
            continue
        if (fragment and path.suffix == ".md"
                and fragment not in anchors(path.read_text(encoding="utf-8"))):
            bad.append(f"{target}: no heading #{fragment} in {path.relative_to(ROOT)}")
    assert not bad, f"{doc.relative_to(ROOT)}: broken links:\n  " + "\n  ".join(bad)


def test_every_doc_is_checked():
    """The docs this test reads are the ones the README sends readers to."""
    names = {p.relative_to(ROOT).as_posix() for p in DOCS}
    assert {"README.md", "docs/cli.md", "docs/computing.md", "docs/limits.md",
            "docs/speed.md", "docs/gallery/index.md"} <= names
