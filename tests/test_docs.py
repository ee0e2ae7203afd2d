"""The documentation site: every page reachable from the home page, the theme pinned."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _nav_pages() -> list[str]:
    text = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    nav = text.split("\nnav:\n", 1)[1].split("\nplugins:", 1)[0]
    return re.findall(r"([\w/]+\.md)", nav)


def test_the_home_page_links_every_page_of_the_nav():
    home = (DOCS / "index.md").read_text(encoding="utf-8")
    linked = set(re.findall(r"\]\(([\w/]+\.md)", home))
    pages = {p for p in _nav_pages() if p != "index.md" and not p.startswith("api/") or p == "api/index.md"}
    assert pages - linked == set()


def test_every_nav_page_exists():
    assert [p for p in _nav_pages() if not (DOCS / p).is_file()] == []


def test_the_theme_is_material_and_pinned():
    assert "name: material" in (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    assert re.search(r"^mkdocs-material==", (ROOT / "constraints.txt").read_text(encoding="utf-8"), re.M)
