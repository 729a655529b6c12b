"""Every link into ``docs/design.md`` (``docs/design.md#anchor``) from the docs, README, the
package and the report names a heading the page has (GitHub's anchor rule: lower case, spaces
to hyphens, punctuation dropped)."""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
LINK = re.compile(r"docs/design\.md#([\w-]+)")


def anchors() -> set[str]:
    heads = re.findall(r"^#+ (.+)$", (REPO / "docs" / "design.md").read_text(), re.M)
    return {re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-") for h in heads}


def linking_files() -> list[Path]:
    files = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
    for folder in ("pipeline", "reports"):
        files += sorted((REPO / folder).rglob("*.py"))
    return files


def test_every_design_link_names_a_heading():
    known = anchors()
    links = [(f.relative_to(REPO), a) for f in linking_files()
             for a in LINK.findall(f.read_text(encoding="utf-8"))]
    assert len(links) >= 10  # the docs do link into the design page
    assert [(str(f), a) for f, a in links if a not in known] == []


def test_every_docs_page_named_exists():
    """``docs/<page>.md`` named anywhere a reader looks (README, docs, package, report,
    manifests) is a page of the repository."""
    files = linking_files() + sorted((REPO / "manifests").rglob("*.toml"))
    named = {m for f in files for m in re.findall(r"docs/[\w-]+\.md", f.read_text(encoding="utf-8"))}
    assert len(named) >= 5
    assert sorted(n for n in named if not (REPO / n).is_file()) == []


# a user's clone has no design notes or issue tracker of the project's own: references go to
# the repository's docs (the patterns are split so this file does not match itself)
FOREIGN = re.compile("DESIGN" + r" ?§|\bissues? #?\d+\b", re.I)


def test_no_reference_to_design_sections_or_issues():
    files = [f for f in linking_files() if f.suffix in (".md", ".py")]
    hits = [f"{f.relative_to(REPO)}:{n}: {line.strip()}" for f in files
            for n, line in enumerate(f.read_text(encoding="utf-8").splitlines(), 1)
            if FOREIGN.search(line)]
    assert hits == []
