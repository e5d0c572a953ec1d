"""docs/configuration.md, the configuration reference, generated from the code (`make figures`).

Every `[section] key` of `SearchConfig` with its default (as `config.toml` writes it), TOML type,
unit, source and meaning, read from the code itself so the page cannot drift from it:

- sections and keys: the fields of `SearchConfig` and of each section's dataclass, in order;
- defaults: `snake_mjx.config.dumps(SearchConfig())`, what `python -m snake_mjx.search` runs with
  (where a section's dataclass has another default of its own, that one is shown too);
- meaning, unit and source: the comment beside a field and the comment lines directly above it in
  its class's source (read with `ast` and `tokenize`), plus a `# --- heading ---` line, which
  applies to the fields after it up to the next blank line; a section's text is its docstring;
- command-line flags: `snake_mjx.search.parser()`: a flag whose help names `(section.key)`, or
  whose destination is the name of one key, sets that key.

The comment conventions it reads (so that a new field documents itself):

    youngs_modulus: float = 8.75e3  # Pa, Sec. 2.2 (a mattress, Inoue and Yamada 2016).

a leading unit before the first `,` or `;` (`m`, `N m`, `A/(N m)`, `m^2`, `deg/s`, `dimensionless`);
the paper's `Sec.`, `Eq.`, `Eqs.`, `Table`, `Figure`, `Appendix` references as the source, or
"our choice" / "our addition" / "the paper is silent" for this project's own values, either in the
field's comment or, for the whole class, in its docstring ("these are our choices"). A field whose
comment lacks a unit, a meaning or a source is still listed, with what it has; `--gaps` lists them.

    python experiments/config_reference.py            # write docs/configuration.md
    python experiments/config_reference.py --check    # exit 1 if it is not up to date
    python experiments/config_reference.py --gaps     # fields whose comment lacks something
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import difflib
import inspect
import io
import re
import sys
import tokenize
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "configuration.md"
SCRIPT = "experiments/config_reference.py"

# Flags whose effect goes beyond setting their own key (the command line's `resolve`).
FLAG_NOTES = {
    "--population": "also sets `truncation_rank` to half of it unless that is set too",
}

_UNIT_TOKEN = re.compile(r"^(?:kg|g|m|cm|mm|s|ms|N|Pa|V|A|W|J|deg|rad|Hz)(?:\^-?\d+)?$")
_PAPER_REF = re.compile(r"\b(Sec\.|Eqs?\.|Table|Figure|Appendix)\s+([A-Z]?\d+(?:\.\d+)*(?:\s*[-–]\s*\d+)?|[A-Z]\b)")
_EXTERNAL_DEFAULT = re.compile(r"\b((?:CoppeliaSim|MuJoCo|ODE|MJX)(?: \d+(?:\.\d+)*)?)'s (?:own |built-in )?defaults?\b")
_OURS = re.compile(r"\bour (?:own )?(?:choice|choices|addition)\b|\bwe choose\b|\bthe paper is silent\b|\bours\b",
                   re.IGNORECASE)
_HEADING = re.compile(r"^-{2,}\s*(.*?)\s*-{2,}$")
_STOP_WORDS = {"the", "and", "sec", "eq", "eqs", "table", "figure", "appendix", "see", "for", "with"}


@dataclasses.dataclass
class Key:
    section: str
    name: str
    default: str  # TOML, as config.toml writes it
    own_default: str | None  # the section dataclass's own default where it differs
    type: str
    unit: str
    source: str
    meaning: str
    gaps: list[str]


@dataclasses.dataclass
class Section:
    name: str
    cls: type
    doc: str
    keys: list[Key]
    flags: list[str]  # Markdown items: which flag sets which key
    derived: list[tuple[str, str]]  # (property, first line of its docstring)


# ---- reading the source -------------------------------------------------------------------------
@dataclasses.dataclass
class _Comments:
    heading: str  # the `# --- ... ---` line that applies to the field ("" if none)
    above: str  # comment lines directly above the field, joined
    beside: str  # the comment on the field's own line(s)


def field_comments(cls) -> dict[str, _Comments]:
    """{field: its comments} from the source of `cls` (a dataclass defined at a module's top)."""
    path = inspect.getsourcefile(cls)
    text = Path(path).read_text()
    lines = text.splitlines()
    comments = {}  # line number -> comment text
    for tok in tokenize.generate_tokens(io.StringIO(text).readline):
        if tok.type == tokenize.COMMENT:
            comments[tok.start[0]] = tok.string.lstrip("#").strip()

    def comment_only(n: int) -> bool:
        return n in comments and lines[n - 1].lstrip().startswith("#")

    node = next((n for n in ast.parse(text).body if isinstance(n, ast.ClassDef) and n.name == cls.__name__), None)
    if node is None:  # not a class at its module's top level: no comments to read
        return {}
    out, heading, previous_end = {}, "", node.lineno
    for stmt in node.body:
        if not (isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name)):
            previous_end = stmt.end_lineno
            continue
        if any(not lines[n - 1].strip() for n in range(previous_end + 1, stmt.lineno)):
            heading = ""  # a blank line ends a heading's group
        block, n = [], stmt.lineno - 1
        while n > previous_end and comment_only(n):
            block.insert(0, comments[n])
            n -= 1
        for i, line in enumerate(block):
            m = _HEADING.match(line)
            if m:
                heading = m.group(1)
                block = block[i + 1:]
                break
        beside = " ".join(comments[n] for n in range(stmt.lineno, stmt.end_lineno + 1)
                          if n in comments and not comment_only(n))
        out[stmt.target.id] = _Comments(heading, " ".join(block), beside)
        previous_end = stmt.end_lineno
    return out


def derived_values(cls) -> list[tuple[str, str]]:
    """(name, first docstring line) of the properties of `cls`: values derived from its keys."""
    out = []
    for name, value in vars(cls).items():
        if isinstance(value, property):
            doc = inspect.getdoc(value) or ""
            out.append((name, " ".join(doc.split("\n\n")[0].split())))
    return out


# ---- unit, source, meaning ----------------------------------------------------------------------
def _is_unit(text: str) -> bool:
    text = text.strip()
    if text == "dimensionless":
        return True
    tokens = [t for t in re.split(r"[ /()*]+", text) if t]
    return 0 < len(tokens) <= 4 and len(text) <= 16 and all(_UNIT_TOKEN.match(t) for t in tokens)


def leading_unit(comment: str) -> tuple[str, str]:
    """(unit, rest) when `comment` starts with a unit followed by `,` `;` or its end, else ("", comment)."""
    m = re.match(r"^([^,;]+)(?:[,;]\s*|$)", comment)
    if m and _is_unit(m.group(1)):
        return m.group(1).strip(), comment[m.end():]
    return "", comment


def paper_refs(text: str) -> list[str]:
    refs = []
    for kind, number in _PAPER_REF.findall(text):
        number = re.sub(r"\s+", "", number).rstrip(".")
        ref = f"{kind} {number}"
        if ref not in refs:
            refs.append(ref)
    return refs


def _first_sentence(text: str) -> str:
    return re.split(r"(?<!Sec)(?<!Eqs)(?<!Eq)(?<!Fig)(?<!e\.g)(?<!i\.e)\.\s+", text, maxsplit=1)[0]


def says_ours(text: str) -> bool:
    return bool(_OURS.search(text))


def has_meaning(text: str) -> bool:
    """Whether `text` says more than a unit and a reference: two words of three letters or more."""
    text = _PAPER_REF.sub(" ", text)
    words = [w for w in re.findall(r"[A-Za-z]{3,}", text) if w.lower() not in _STOP_WORDS]
    return len(words) >= 2


# ---- the model of the page ----------------------------------------------------------------------
def _toml_defaults(cfg) -> dict[tuple[str, str], str]:
    """{(section, key): TOML value} as `dumps(cfg)` writes them."""
    from snake_mjx.config import dumps

    out, section = {}, None
    for line in dumps(cfg).splitlines():
        if line.startswith("[") and line.endswith("]"):
            section = line[1:-1]
        elif " = " in line and section is not None:
            key, value = line.split(" = ", 1)
            out[section, key] = value
    return out


def _toml_type(field: dataclasses.Field, value) -> str:
    annotation = field.type if isinstance(field.type, str) else getattr(field.type, "__name__", str(field.type))
    names = {"bool": "boolean", "int": "integer", "float": "float", "str": "string"}
    m = re.fullmatch(r"tuple\[(\w+), \.\.\.\]|list\[(\w+)\]", annotation)  # tuple[float, ...]
    if m:
        element = m.group(1) or m.group(2)
        return f"array of {names.get(element, element)}"
    if isinstance(value, (tuple, list)):
        kinds = sorted({names.get(type(x).__name__, type(x).__name__) for x in value})
        return f"array of {' or '.join(kinds)}" if kinds else "array"
    return names.get(type(value).__name__, annotation)


def cli_flags() -> dict[tuple[str, str], list[str]]:
    """{(section, key): Markdown items for the flags of `python -m snake_mjx.search` that set it}."""
    from snake_mjx import search
    from snake_mjx.config import SearchConfig

    keys = {(s.name, f.name) for s in dataclasses.fields(SearchConfig)
            for f in dataclasses.fields(getattr(SearchConfig(), s.name))}
    by_name = {}
    for section, key in keys:
        by_name.setdefault(key, []).append((section, key))
    p = search.parser()
    out: dict[tuple[str, str], list[str]] = {}
    seen_flags = set()
    for action in p._actions:
        longs = [o for o in action.option_strings if o.startswith("--")]
        if not longs or isinstance(action, argparse._HelpAction):
            continue
        flag = longs[0]
        seen_flags.add(flag)
        help_text = action.help or ""
        named = [k for k in re.findall(r"\(([a-z_]+\.[A-Za-z_]+)\)", help_text) if tuple(k.split(".")) in keys]
        same_name = by_name.get(action.dest, [])
        targets = [tuple(k.split(".")) for k in named] or (same_name if len(same_name) == 1 else [])
        if not targets:
            continue
        takes = action.nargs != 0
        usage = f"`{flag} {action.metavar or action.dest.upper()}`" if takes else f"`{flag}`"
        what = re.sub(r"\s*\([a-z_]+\.[A-Za-z_]+\)", "", help_text).strip()
        note = FLAG_NOTES.get(flag)
        for section, key in targets:
            item = f"{usage} sets `{key}`" + (f" ({what})" if what else "") + (f"; {note}" if note else "")
            out.setdefault((section, key), []).append(item)
    missing = set(FLAG_NOTES) - seen_flags
    if missing:
        raise SystemExit(f"{SCRIPT}: FLAG_NOTES names flags that snake_mjx.search no longer has: "
                         f"{', '.join(sorted(missing))}")
    return out


_NUMERIC = ("float", "array of float", "array")


def describe(section: str, field: dataclasses.Field, value, c: _Comments, class_ours: bool,
             default: str, own_default: str) -> Key:
    """One key's row from its comments: the unit, the source and the meaning they state."""
    unit, beside_rest = leading_unit(c.beside)
    above_unit, above_rest = leading_unit(c.above)
    if unit:
        meaning = " ".join(x for x in (c.above, beside_rest) if x)
    elif above_unit:
        unit, meaning = above_unit, " ".join(x for x in (above_rest, c.beside) if x)
    else:
        meaning = " ".join(x for x in (c.above, c.beside) if x)
    if c.heading:
        meaning = f"*{c.heading[:1].upper() + c.heading[1:]}.* {meaning}".strip()
    kind = _toml_type(field, value)
    numeric = kind in _NUMERIC
    if not unit and numeric:  # a unit in parentheses: "Young's moduli (Pa, soft floor only)"
        for m in re.finditer(r"\(([^,;()]+(?:\([^()]*\))?)[,;)]", c.above + " " + c.beside):
            if _is_unit(m.group(1)):
                unit = m.group(1).strip()
                break
    own_text = " ".join((c.heading, c.above, c.beside))
    refs = paper_refs(own_text)
    # another tool's default as a source only where the field's own comment begins with it (a
    # block comment may name other fields' defaults further on)
    external = []
    for name in _EXTERNAL_DEFAULT.findall(_first_sentence(c.above) + " " + c.beside):
        if f"{name} default" not in external:
            external.append(f"{name} default")
    ours = says_ours(own_text) or (class_ours and not refs and not external)
    source = "; ".join(refs + external + (["ours"] if ours else []))
    gaps = [what for what, missing in (("unit", numeric and not unit), ("meaning", not has_meaning(meaning)),
                                       ("source", not source)) if missing]
    return Key(section, field.name, default, own_default if own_default != default else None, kind,
               unit or ("" if numeric else "—"), source, meaning, gaps)


def reference() -> list[Section]:
    """The page's content: every section of SearchConfig and every key of it."""
    from snake_mjx.config import SearchConfig

    cfg = SearchConfig()
    defaults = _toml_defaults(cfg)
    flags = cli_flags()
    sections = []
    for sec in dataclasses.fields(SearchConfig):
        value = getattr(cfg, sec.name)
        cls = type(value)
        own = _toml_defaults(dataclasses.replace(cfg, **{sec.name: cls()}))  # the dataclass's defaults
        doc = inspect.getdoc(cls) or ""
        comments = field_comments(cls)
        keys = [describe(sec.name, f, getattr(value, f.name), comments.get(f.name, _Comments("", "", "")),
                         says_ours(doc), defaults[sec.name, f.name], own[sec.name, f.name])
                for f in dataclasses.fields(cls)]
        section_flags = [item for k in keys for item in flags.get((sec.name, k.name), [])]
        sections.append(Section(sec.name, cls, doc, keys, section_flags, derived_values(cls)))
    return sections


# ---- the page -----------------------------------------------------------------------------------
def _cell(text: str) -> str:
    return " ".join(text.split()).replace("|", "\\|")


def render(sections: list[Section] | None = None) -> str:
    """The text of docs/configuration.md."""
    from snake_mjx.config import schema

    sections = reference() if sections is None else sections
    schema_doc = inspect.getdoc(schema) or ""
    out = [
        "# Configuration reference",
        "",
        f"<!-- Generated by {SCRIPT} from snake_mjx/config/schema.py and snake_mjx/search.py;",
        f"     do not edit: `make figures` (or `python {SCRIPT}`) rewrites it, `--check` tests it. -->",
        "",
        "Every setting of a search is a key of one section of `SearchConfig`"
        " (snake_mjx/config/schema.py). A run's values come from, later winning: the defaults below,"
        " a TOML file (`--config FILE`, one `[section]` table per section, any subset of keys),"
        " the command-line flags named under each section, and `--set section.key=value`"
        " (repeatable; the value in TOML syntax, a bare word being a string), which sets any key."
        " Every search writes `config.toml` into its output folder with every resolved value, so"
        " that file alone reproduces the run. Unknown sections or keys and wrongly typed values are"
        " refused with one `error:` line.",
        "",
        "> " + "\n> ".join(schema_doc.splitlines()).replace("\n> \n", "\n>\n"),
        "",
        "Columns: **Default** is what `python -m snake_mjx.search` runs with, as TOML (where the"
        " section's dataclass has another default of its own, used by the library and the other"
        " commands, it follows in parentheses). **Unit**: — for values that have none; empty where"
        " the code does not state it. **Source**: *Sec.*, *Eq.*, *Table*, *Figure* and *Appendix*"
        " are the paper's; *ours* is this project's choice, with its reason in **Meaning** or in the"
        " section's text; empty where the code does not state it. **Meaning** is the code's comment"
        " on the key.",
        "",
        " ".join(f"[`[{s.name}]`](#{s.name})" for s in sections),
        "",
    ]
    for s in sections:
        out += [f"## [{s.name}]", "", f"`{s.cls.__name__}`: " + s.doc.replace("\n\n", "\n\n", 1), ""]
        set_any = f"`--set {s.name}.KEY=VALUE` sets any key."
        if s.flags:
            out += ["Command line (`python -m snake_mjx.search`): " + "; ".join(s.flags) + ". " + set_any, ""]
        else:
            out += [f"Command line (`python -m snake_mjx.search`): no flag of its own; {set_any}", ""]
        out += ["| Key | Default | Type | Unit | Source | Meaning |", "|---|---|---|---|---|---|"]
        for k in s.keys:
            default = f"`{k.default}`" + (f" (`{k.own_default}` in `{s.cls.__name__}`)" if k.own_default else "")
            out.append(f"| `{k.name}` | {_cell(default)} | {k.type} | {_cell(k.unit)} | {_cell(k.source)} "
                       f"| {_cell(k.meaning)} |")
        if s.derived:
            out += ["", "Derived from these keys (properties of `" + s.cls.__name__ + "`, not keys):", ""]
            out += [f"- `{name}`" + (f": {_cell(doc)}" if doc else "") for name, doc in s.derived]
        out.append("")
    return "\n".join(out)


def gaps(sections: list[Section] | None = None) -> list[str]:
    """'section.key: lacks unit, source' for every key whose comment lacks something."""
    sections = reference() if sections is None else sections
    return [f"{k.section}.{k.name}: lacks {', '.join(k.gaps)}" for s in sections for k in s.keys if k.gaps]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=DOC, help=f"the page to write (default {DOC.relative_to(ROOT)})")
    p.add_argument("--check", action="store_true", help="exit 1 if the page differs from what would be written")
    p.add_argument("--gaps", action="store_true", help="list the keys whose comment lacks a unit, meaning or source")
    a = p.parse_args(argv)
    sections = reference()
    if a.gaps:
        print("\n".join(gaps(sections)))
        return 0
    text = render(sections)
    if a.check:
        current = a.out.read_text() if a.out.exists() else ""
        if current != text:
            diff = list(difflib.unified_diff(current.splitlines(), text.splitlines(), str(a.out), "generated",
                                             lineterm="", n=0))
            print(f"{a.out} is out of date with the code: run `python {SCRIPT}` and commit it\n"
                  + "\n".join(diff[:40]) + ("\n..." if len(diff) > 40 else ""), file=sys.stderr)
            return 1
        return 0
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(text)
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
