"""Fail when a built site shows a raw reST role or math directive: ``python docs/_ext/check_site.py SITE``.

``make test`` runs it on the site it builds. The roles are rewritten into Markdown by
``docs/_ext/roles.py``; a role this check finds is one that the rewriting missed (a new role kind,
or a docstring mkdocstrings does not hand to griffe's extensions).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

RAW = re.compile(r":(?:py:)?(?:func|class|meth|mod|data|attr|exc|obj|const|math|ref|doc|term):`|\.\. math::")


def raw_roles(site: Path) -> dict[str, int]:
    """``{page: number of raw roles}`` for every HTML page of ``site`` that has any."""
    found = {}
    for page in sorted(site.rglob("*.html")):
        text = page.read_text(encoding="utf-8")
        text = re.sub(r"<pre\b.*?</pre>", "", text, flags=re.DOTALL)  # code examples may quote a role
        n = len(RAW.findall(text))
        if n:
            found[str(page.relative_to(site))] = n
    return found


if __name__ == "__main__":
    site = Path(sys.argv[1] if len(sys.argv) > 1 else "site")
    if not any(site.rglob("*.html")):
        sys.exit(f"{site}: no built site (run mkdocs build first)")
    bad = raw_roles(site)
    for page, n in bad.items():
        print(f"{site / page}: {n} raw reST role(s) or math directive(s)")
    sys.exit(1 if bad else 0)
