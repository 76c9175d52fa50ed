"""`simstairs <command> --help`: a command's purpose and its config keys, with their defaults
and one-line docs taken from the structured-config dataclasses.

A field's doc is the `#:` comment block above it (or a `#:` comment after it on its line), else
its entry in the dataclass docstring (`name: text`, `a, b: text`, continuation lines indented
further). Nested dataclass fields are listed as dotted keys (`modeling.min_points`).
"""

from __future__ import annotations

import ast
import dataclasses
import difflib
import inspect
import re
import textwrap
from functools import lru_cache
from importlib import import_module
from importlib.util import find_spec
from typing import Any

_ENTRY = re.compile(r"^(\s*)([a-z_][a-z0-9_]*(?:\s*,\s*[a-z_][a-z0-9_]*)*)\s*:\s+(\S.*)$")
_INLINE = re.compile(r";\s+([a-z_][a-z0-9_]*):\s+")

def _width() -> int:
    """Characters of a help line: the terminal's (COLUMNS), 80 to 160; 100 when unknown."""
    import shutil

    return min(max(shutil.get_terminal_size((100, 24)).columns, 80), 160)


def _docstring_entries(klass: type, names: set[str]) -> dict[str, str]:
    """`name: text` entries of the class docstring whose names are all fields."""
    doc = inspect.cleandoc(klass.__doc__ or "")
    out: dict[str, str] = {}
    lines = doc.splitlines()
    i = 0
    while i < len(lines):
        m = _ENTRY.match(lines[i])
        keys = [k.strip() for k in m.group(2).split(",")] if m else []
        if not m or not all(k in names for k in keys):
            i += 1
            continue
        indent, text = len(m.group(1)), [m.group(3).strip()]
        i += 1
        while i < len(lines) and lines[i].strip() and \
                len(lines[i]) - len(lines[i].lstrip()) > indent:
            text.append(lines[i].strip())
            i += 1
        joined = " ".join(text)
        # "a: text; b: other text" on one entry: b gets its own
        parts = _INLINE.split(joined)
        for k in keys:
            out.setdefault(k, parts[0].strip())
        for k, t in zip(parts[1::2], parts[2::2]):
            if k in names:
                out.setdefault(k, t.strip())
    return out


def _comment_docs(klass: type, names: set[str]) -> dict[str, str]:
    """`#:` comments of the class body: the block right above a field, or one after it."""
    try:
        lines, _ = inspect.getsourcelines(klass)
    except (OSError, TypeError):
        return {}
    src = textwrap.dedent("".join(lines))
    try:
        tree = ast.parse(src)
    except SyntaxError:
        return {}
    body = src.splitlines()
    out: dict[str, str] = {}
    cls = tree.body[0]
    for node in getattr(cls, "body", []):
        if not (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)):
            continue
        name = node.target.id
        if name not in names:
            continue
        block, j = [], node.lineno - 2
        while j >= 0 and body[j].strip().startswith("#:"):
            block.insert(0, body[j].strip()[2:].strip())
            j -= 1
        if not block:
            tail = re.search(r"#:\s*(.*)$", body[node.lineno - 1])
            if tail:
                block = [tail.group(1)]
        if block:
            out[name] = " ".join(b for b in block if b)
    return out


@lru_cache(maxsize=None)
def field_docs(schema: type) -> dict[str, str]:
    """Field name -> its doc (one string, unwrapped) for a dataclass, its bases included."""
    out: dict[str, str] = {}
    for klass in reversed(schema.__mro__):
        if not dataclasses.is_dataclass(klass):
            continue
        names = {f.name for f in dataclasses.fields(klass)}
        out.update(_docstring_entries(klass, names))
        out.update(_comment_docs(klass, names))  # a `#:` comment wins over the docstring
    return out


def _is_instance(v: Any) -> bool:
    return dataclasses.is_dataclass(v) and not isinstance(v, type)


def fmt_value(v: Any, limit: int = 48) -> str:
    """A compact YAML-like rendering of a config value, at most `limit` characters."""
    def f(x: Any) -> str:
        if x is None:
            return "null"
        if isinstance(x, bool):
            return "true" if x else "false"
        if isinstance(x, str):
            return x if x and not re.search(r"[\s,:\[\]{}#]", x) else repr(x)
        if _is_instance(x):
            x = {fl.name: getattr(x, fl.name) for fl in dataclasses.fields(x)}
        if isinstance(x, dict):
            return "{" + ", ".join(f"{k}: {f(w)}" for k, w in x.items()) + "}"
        if isinstance(x, (list, tuple)):
            return "[" + ", ".join(f(w) for w in x) + "]"
        return str(getattr(x, "value", x))  # enums by value

    s = f(v)
    if len(s) > limit:
        more = f" ({len(v)} items)" if isinstance(v, (list, tuple, dict)) else ""
        s = s[:max(8, limit - 3 - len(more))].rstrip(", ") + "..." + more
    return s


def config_keys(obj: Any, prefix: str = "") -> list[tuple[str, Any, str]]:
    """(dotted key, value, doc) of every leaf of a structured-config object; a nested
    dataclass is expanded into its own keys (its doc: its class docstring's first line)."""
    docs = field_docs(type(obj))
    rows: list[tuple[str, Any, str]] = []
    for fl in dataclasses.fields(obj):
        v = getattr(obj, fl.name)
        key = prefix + fl.name
        if _is_instance(v):
            rows += config_keys(v, key + ".")
        else:
            rows.append((key, v, docs.get(fl.name, "")))
    return rows


def schema_keys(schema: type, prefix: str = "") -> list[str]:
    """Every dotted key of a schema class (nested dataclass fields expanded)."""
    import typing

    out: list[str] = []
    try:
        hints = typing.get_type_hints(schema)
    except Exception:  # an unresolvable annotation: only the field names
        hints = {}
    for fl in dataclasses.fields(schema):
        t = hints.get(fl.name)
        if isinstance(t, type) and dataclasses.is_dataclass(t):
            out += schema_keys(t, prefix + fl.name + ".")
        else:
            out.append(prefix + fl.name)
    return out


def nearest_keys(key: str, here: list[str], schema: type, n: int = 3) -> list[str]:
    """The known keys closest to the unknown `key`: among the keys at its level (`here`,
    given with their dotted parent) and every dotted key of the schema, also by its last
    part (`min_point` -> `modeling.min_points`)."""
    every = schema_keys(schema)
    found = difflib.get_close_matches(key, here, n=n, cutoff=0.6)
    found += difflib.get_close_matches(key, every, n=n, cutoff=0.6)
    last = key.rpartition(".")[2]
    by_last: dict[str, list[str]] = {}
    for k in every:
        by_last.setdefault(k.rpartition(".")[2], []).append(k)
    for name in difflib.get_close_matches(last, list(by_last), n=n, cutoff=0.75):
        found += by_last[name]
    return list(dict.fromkeys(found))[:n]


def _first_paragraph(doc: str | None) -> str:
    doc = inspect.cleandoc(doc or "")
    return " ".join(doc.split("\n\n")[0].split())


def _module_doc(module: str) -> str | None:
    """A module's docstring read from its source (nothing is imported)."""
    try:
        spec = find_spec(module)
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.origin or not spec.origin.endswith(".py"):
        return None
    with open(spec.origin, encoding="utf-8") as fh:
        return ast.get_docstring(ast.parse(fh.read()))


def purpose(command: str, module: str, fallback: str) -> tuple[str, str]:
    """(usage example, purpose) of a command from the first docstring paragraph of its app
    module, a module it refers to ("see simstairs.x") or its `run` function; `fallback`
    (the command table's line) where none says more."""
    line = _first_paragraph(_module_doc(module))
    usage, text = "", line
    m = re.match(r"^`(simstairs [^`]*)`:?\s*(.*)$", line)
    if m:
        usage, text = m.group(1), m.group(2)
    see = re.match(r"^see (simstairs(?:\.\w+)+)\.?$", text)
    if see:
        text = _first_paragraph(_module_doc(see.group(1)))
        text = re.sub(r"^`simstairs \w+`:\s*", "", text)
        text = re.sub(r"\s*\(`simstairs \w+`\)", "", text)
    if not text:
        try:
            text = _first_paragraph(import_module(module).run.__doc__)
        except (ImportError, AttributeError):
            text = ""
    if usage.split() == ["simstairs", command]:
        usage = ""  # no example arguments
    return usage, (text or fallback)


def _rows(pairs: list[tuple[str, str]], indent: int = 2) -> list[str]:
    """`left  doc` rows with the docs in one column; a long left part puts its doc on the
    next line."""
    col = min(max((len(a) for a, _ in pairs), default=0), 40) + indent + 2
    width = _width()
    out = []
    for left, doc in pairs:
        room = max(30, width - 1 - col)
        if len(doc) > room:
            doc = doc[:room - 3].rsplit(" ", 1)[0] + "..."
        if not doc:
            out.append(" " * indent + left)
        elif len(left) + indent + 2 <= col:
            out.append((" " * indent + left).ljust(col) + doc)
        else:
            out += [" " * indent + left, " " * col + doc]
    return out


_YAML_COMMENT = re.compile(r"^([A-Za-z_]\w*):[^#]*?\s#\s*(\S.*)$")


def yaml_comments(path) -> dict[str, str]:
    """Top-level `key: value  # comment` of a YAML preset: key -> comment (the fallback doc
    of a field whose dataclass documents nothing)."""
    try:
        with open(path, encoding="utf-8") as fh:
            lines = fh.read().splitlines()
    except OSError:
        return {}
    return {m.group(1): m.group(2).strip() for m in map(_YAML_COMMENT.match, lines) if m}


def command_help(command: str, module: str, one_line: str, schema: type, cfg: Any,
                 groups: dict[str, tuple[str, list[str]]],
                 preset_docs: dict[str, str] | None = None) -> str:
    """The text of `simstairs <command> --help`. `cfg`: the composed config (its values are
    the defaults shown); `groups`: config group -> (chosen preset, its presets);
    `preset_docs`: dotted key -> the comment beside it in a YAML preset (used where the
    dataclass documents nothing)."""
    preset_docs = preset_docs or {}
    usage, text = purpose(command, module, one_line)
    lines = [f"usage: simstairs {command} [key=value ...] [group=preset ...] [--cfg] [--help]"]
    if usage:
        lines.append(f"  e.g. {usage}")
    lines += ["", f"{command}: {text}"]
    if text.rstrip(".") != one_line.rstrip("."):
        lines.append(f"  ({one_line})")
    if groups:
        lines += ["", "presets (conf/<group>/<preset>.yaml), chosen by group=preset:"]
        lines += _rows([(f"{g}={chosen}", "presets: " + ", ".join(opts))
                        for g, (chosen, opts) in groups.items()])
    lines += ["", f"config keys (schema {schema.__module__}.{schema.__qualname__}), "
                  f"with the values they have now:"]
    lines += _rows([(f"{k}={fmt_value(v)}", doc or preset_docs.get(k, ""))
                    for k, v, doc in config_keys(cfg)])
    lines += ["", "set one: key=value; lists: key=[a,b]; nested: a.b=value; "
                  f"the whole config as YAML: simstairs {command} --cfg"]
    return "\n".join(lines)
