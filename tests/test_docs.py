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


def _roles_module():
    import importlib.util

    spec = importlib.util.spec_from_file_location("docs_roles", DOCS / "_ext" / "roles.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_roles_become_cross_references_and_mathjax():
    roles = _roles_module()
    out = roles.rewrite("See :func:`~singletrack.simulation.simulate`, :class:`xarray.Dataset` and "
                        ":math:`\\tau_z`.\n\n.. math::\n\n    a = b\n\nEnd.")
    assert out == ('See <autoref optional identifier="singletrack.simulation.simulate"><code>simulate()</code>'
                   "</autoref>, <code>xarray.Dataset</code> and \\(\\tau_z\\).\n\n\\[\na = b\n\\]\n\nEnd.")


def test_no_docstring_of_the_package_keeps_a_raw_role_for_the_site():
    """Every docstring as the API reference shows it (griffe with docs/_ext/roles.py, as mkdocs.yml loads it)."""
    import griffe

    roles = _roles_module()
    pkg = griffe.load("singletrack", search_paths=[str(ROOT / "src")], extensions=griffe.load_extensions(
        roles.RolesToMarkdown()))
    sys_path_check = _site_check_module()
    bad = []

    def walk(obj, seen=set()):  # noqa: B006 - one walk
        if id(obj) in seen or obj.is_alias:
            return
        seen.add(id(obj))
        if obj.docstring is not None and sys_path_check.RAW.search(obj.docstring.value):
            bad.append(obj.path)
        for m in obj.members.values():
            walk(m)

    walk(pkg)
    assert bad == []


def _site_check_module():
    import importlib.util

    spec = importlib.util.spec_from_file_location("docs_check_site", DOCS / "_ext" / "check_site.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_site_check_finds_a_raw_role(tmp_path):
    check = _site_check_module()
    (tmp_path / "a.html").write_text("<p>see :func:`simulate`</p><pre>:func:`quoted`</pre>")
    (tmp_path / "b.html").write_text("<p>see <code>simulate()</code></p>")
    assert check.raw_roles(tmp_path) == {"a.html": 1}
