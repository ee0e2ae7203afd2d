"""A griffe extension for the API reference: the docstrings' reST roles become Markdown.

The package's docstrings follow numpydoc, whose cross-references and formulas are Sphinx roles
(``:func:`simulate```, ``:math:`\\tau_z```) and ``.. math::`` directives. mkdocstrings renders
docstrings as Markdown, where those would stay raw text. This extension rewrites them when
mkdocstrings loads the package (the sources keep numpydoc, which ``help()`` and IDEs read):

* ``:func:`target```, ``:class:``, ``:meth:``, ``:mod:``, ``:data:``, ``:attr:``, ``:exc:``,
  ``:obj:`` → a cross-reference of mkdocs-autorefs to the object's entry in the reference,
  titled as Sphinx would title it (``~a.b.c`` shows ``c``); ``target`` is resolved as Python
  resolves a name in the docstring's scope (the module's imports, then the package). A reference
  to something the site does not render (numpy, xarray, a private helper) is an *optional*
  reference: it shows as code, without a link and without a warning;
* ``:math:`x``` → ``\\(x\\)`` and a ``.. math::`` block → ``\\[ … \\]``, which
  ``pymdownx.arithmatex`` hands to MathJax (``mkdocs.yml``).

``tests/test_docs.py`` checks that no role survives this rewriting in any docstring, and
``make test`` checks the built site (``docs/_ext/check_site.py``).
"""

from __future__ import annotations

import html
import re
import textwrap

import griffe

ROLE = re.compile(r":(?:py:)?(func|class|meth|mod|data|attr|exc|obj|const|math|ref|doc|term):`([^`]+)`")
MATH_BLOCK = re.compile(r"^(?P<indent>[ \t]*)\.\. math::[ \t]*(?P<arg>[^\n]*)\n(?P<body>(?:(?:[ \t]*\n)|(?:(?P=indent)[ \t]+[^\n]*\n))*)",
                        re.MULTILINE)


def _math_block(m: re.Match) -> str:
    indent = m.group("indent")
    body = textwrap.dedent(m.group("body")).strip("\n")
    lines = [ln for ln in body.splitlines() if not ln.strip().startswith(":")]  # :label: and other options
    first = m.group("arg").strip()
    tex = "\n".join(([first] if first else []) + lines).strip()
    return f"{indent}\\[\n" + textwrap.indent(tex, indent) + f"\n{indent}\\]\n\n"


def _target(obj, name: str) -> str | None:
    """The full path of ``name`` as seen from ``obj`` (None when it cannot be resolved)."""
    name = name.lstrip(".")
    head, _, rest = name.partition(".")
    scope = obj
    while scope is not None:
        try:
            base = scope.resolve(head)
        except Exception:  # noqa: BLE001 - griffe's NameResolutionError, or an alias it cannot follow
            base = None
        if base:
            return f"{base}.{rest}" if rest else base
        scope = scope.parent
    return None


def rewrite(text: str, obj=None) -> str:
    """``text`` with its reST roles and math directives as Markdown (module docstring)."""
    text = MATH_BLOCK.sub(_math_block, text if text.endswith("\n") else text + "\n").rstrip("\n")

    def role(m: re.Match) -> str:
        kind, body = m.group(1), m.group(2)
        if kind == "math":
            return f"\\({body}\\)"
        title, target = body, body
        explicit = re.fullmatch(r"(.*?)\s*<(.+)>", body, re.DOTALL)
        if explicit:
            title, target = explicit.group(1), explicit.group(2)
        elif body.startswith("~"):
            target = body[1:]
            title = target.rsplit(".", 1)[-1]
        target = target.lstrip("~").strip()
        if kind in ("func", "meth") and not explicit and not title.endswith(")"):
            title = f"{title}()"
        if kind in ("ref", "doc", "term"):
            return f"`{title}`"
        full = None
        if obj is not None:
            full = _target(obj, target)
        if full is None and target.startswith("singletrack"):
            full = target
        code = f"<code>{html.escape(title.lstrip('.'))}</code>"
        if full is None:
            return code
        return f'<autoref optional identifier="{html.escape(full)}">{code}</autoref>'

    return ROLE.sub(role, text)


class RolesToMarkdown(griffe.Extension):
    """Rewrite every docstring of the loaded package (module docstring)."""

    def on_package(self, *, pkg, **kwargs) -> None:
        seen = set()

        def walk(obj):
            if id(obj) in seen or obj.is_alias:
                return
            seen.add(id(obj))
            if obj.docstring is not None:
                obj.docstring.value = rewrite(obj.docstring.value, obj)
            for member in obj.members.values():
                if not member.is_alias:
                    walk(member)

        walk(pkg)
