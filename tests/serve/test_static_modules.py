"""The page's ES modules fit together: every name a module imports is
exported by the module it names, and no module uses another's exported
function without importing it (a browser would fail only when the code
path runs)."""

from __future__ import annotations

import re

import pytest

from tests.conftest import REPO

STATIC = REPO / "src" / "earlybird" / "serve" / "static"


def _strip(src: str) -> str:
    """The code without comments, strings, template text and regex literals
    (what is left: identifiers, operators, and the ``${...}`` of templates)."""
    out: list[str] = []
    i, n = 0, len(src)
    nesting: list[str] = []  # "`" inside a template's text, "{" inside code braces
    while i < n:
        c = src[i]
        if nesting and nesting[-1] == "`":  # template text
            if c == "\\":
                i += 2
            elif c == "`":
                nesting.pop()
                i += 1
            elif src.startswith("${", i):
                nesting.append("{")
                i += 2
            else:
                i += 1
            continue
        if src.startswith("//", i):
            end = src.find("\n", i)
            i = n if end < 0 else end
        elif src.startswith("/*", i):
            end = src.find("*/", i)
            i = n if end < 0 else end + 2
        elif c in "'\"":
            j = i + 1
            while j < n and src[j] != c:
                j += 2 if src[j] == "\\" else 1
            out.append(" ")
            i = j + 1
        elif c == "`":
            nesting.append("`")
            i += 1
        elif c == "}" and nesting and nesting[-1] == "{":
            nesting.pop()
            if nesting and nesting[-1] == "`":
                i += 1  # the end of a ${...}: back in the template's text
            else:
                out.append(c)
                i += 1
        elif c == "/" and _starts_regex(out):
            i = _regex_end(src, i)
            out.append(" ")
        else:
            if c == "{" and nesting:
                nesting.append("{")
            out.append(c)
            i += 1
    return "".join(out)


def _starts_regex(out: list[str]) -> bool:
    """Whether a "/" here begins a regex literal (after an operator or an opening)."""
    text = "".join(out[-20:]).rstrip()
    return not text or text[-1] in "(,=:[!&|?{};"


def _regex_end(src: str, i: int) -> int:
    """The index after the regex literal starting at ``i`` (and its flags)."""
    j = i + 1
    while j < len(src) and src[j] != "/":
        if src[j] == "\\":
            j += 1
        elif src[j] == "[":
            while j < len(src) and src[j] != "]":
                j += 1
        j += 1
    j += 1
    while j < len(src) and src[j].isalpha():
        j += 1
    return j


def _modules() -> dict[str, str]:
    return {p.name: p.read_text(encoding="utf-8") for p in sorted(STATIC.glob("*.js"))}


def _exports(text: str) -> set[str]:
    return set(re.findall(r"^export (?:async )?(?:function|const|let) ([A-Za-z_$][\w$]*)", text,
                          re.M))


def test_every_import_is_exported():
    modules = _modules()
    for name, text in modules.items():
        for names, other in re.findall(r"^import \{([^}]*)\} from '\./([^']+)';", text, re.M):
            assert other in modules, (name, other)
            missing = {n.strip() for n in names.split(",")} - _exports(modules[other])
            assert not missing, f"{name} imports {sorted(missing)} that {other} does not export"


@pytest.mark.parametrize("name", sorted(p.name for p in STATIC.glob("*.js")))
def test_no_module_uses_another_s_function_without_importing_it(name):
    modules = _modules()
    owner = {n: m for m, t in modules.items() for n in _exports(t)}
    text = modules[name]
    imported = {n.strip() for names in re.findall(r"^import \{([^}]*)\} from", text, re.M)
                for n in names.split(",")}
    code = _strip(text).replace("...", " ")
    # identifiers, not properties (after a dot) nor object keys (before a colon)
    used = set(re.findall(r"(?<![\w$.])([A-Za-z_$][\w$]*)(?![\w$])(?!\s*:)", code))
    wrong = sorted(n for n in used if owner.get(n, name) != name and n not in imported)
    assert not wrong, f"{name} uses {wrong} without importing them"
