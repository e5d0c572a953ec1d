"""docs/configuration.md (experiments/config_reference.py): every key of every section, once, with
its default, and the committed page the one the code generates (a key added without
regenerating the page fails here). No simulation: only the config and the argument parser."""

from __future__ import annotations

import dataclasses
import importlib.util
import sys
import textwrap
import tomllib
from pathlib import Path

from snake_mjx.config import SearchConfig
from snake_mjx.config.files import to_dict

ROOT = Path(__file__).resolve().parents[1]


def load_generator():
    spec = importlib.util.spec_from_file_location("config_reference", ROOT / "experiments" / "config_reference.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up while the class is built
    spec.loader.exec_module(mod)
    return mod


def section_blocks(text: str) -> dict[str, list[str]]:
    """{section: its lines} from '## [section]' to the next '## ' heading."""
    blocks, current = {}, None
    for line in text.splitlines():
        if line.startswith("## "):
            current = line[3:].strip()
            assert current not in blocks, f"section heading {current} appears twice"
            blocks[current] = []
        elif current is not None:
            blocks[current].append(line)
    return blocks


def test_every_key_once_with_its_default():
    gen = load_generator()
    text = gen.render()
    blocks = section_blocks(text)
    values = to_dict(SearchConfig())
    sections = [f.name for f in dataclasses.fields(SearchConfig)]
    assert list(blocks) == [f"[{s}]" for s in sections]
    for section in sections:
        lines = blocks[f"[{section}]"]
        for field in dataclasses.fields(getattr(SearchConfig(), section)):
            rows = [line for line in lines if line.startswith(f"| `{field.name}` |")]
            assert len(rows) == 1, f"{section}.{field.name}: {len(rows)} rows in docs/configuration.md"
            default = rows[0].split(" | ")[1]
            assert default.startswith("`"), rows[0]
            toml_text = default[1:].split("`", 1)[0]
            assert tomllib.loads(f"v = {toml_text}")["v"] == values[section][field.name], rows[0]
        # nothing but the keys: one table row per field
        table = [line for line in lines if line.startswith("| `")]
        assert len(table) == len(dataclasses.fields(getattr(SearchConfig(), section)))


def test_committed_page_is_up_to_date():
    gen = load_generator()
    committed = (ROOT / "docs" / "configuration.md").read_text()
    assert committed == gen.render(), ("docs/configuration.md is out of date with snake_mjx/config/schema.py: "
                                       "run `python experiments/config_reference.py` and commit it")


def test_check_flag(tmp_path):
    gen = load_generator()
    page = tmp_path / "configuration.md"
    assert gen.main(["--out", str(page)]) == 0
    assert gen.main(["--check", "--out", str(page)]) == 0
    page.write_text(page.read_text().replace("| `n_links` |", "| `n_link` |"))
    assert gen.main(["--check", "--out", str(page)]) == 1


def test_flags_name_their_keys():
    gen = load_generator()
    flags = gen.cli_flags()
    assert any("`--population" in item for item in flags["ga", "population"])
    assert any("`--floor " in item for item in flags["floor", "kind"])
    assert any("`--aggregate" in item for item in flags["run", "aggregate"])  # by its destination
    assert not any("--set" in item for items in flags.values() for item in items)


def test_comment_reading(tmp_path, monkeypatch):
    """Beside and above comments, a leading unit, paper references, a heading's group and its end."""
    (tmp_path / "cfgref_sample.py").write_text(textwrap.dedent('''
        import dataclasses

        @dataclasses.dataclass(frozen=True)
        class Sample:
            """A sample section."""

            mass: float = 1.0  # kg, Sec. 2.1: the whole robot.
            # Spring of one block,
            # from Eq. 1.
            stiffness: float = 2.0  # N/m
            count: int = 3
            # --- pool (our choice) ---
            # Cells per link.
            window: int = 9
            margin: float = 0.01  # m; the capture margin

            later: bool = True  # no heading here
    '''))
    monkeypatch.syspath_prepend(str(tmp_path))
    import cfgref_sample

    gen = load_generator()
    c = gen.field_comments(cfgref_sample.Sample)
    assert c["mass"].beside == "kg, Sec. 2.1: the whole robot." and c["mass"].above == ""
    assert c["stiffness"].above == "Spring of one block, from Eq. 1." and c["stiffness"].beside == "N/m"
    assert c["count"] == gen._Comments("", "", "")
    assert c["window"].heading == "pool (our choice)" and c["window"].above == "Cells per link."
    assert c["margin"].heading == "pool (our choice)"
    assert c["later"].heading == ""
    assert gen.leading_unit("kg, Sec. 2.1: the whole robot.") == ("kg", "Sec. 2.1: the whole robot.")
    assert gen.leading_unit("A/(N m), lambda in Eq. 8") == ("A/(N m)", "lambda in Eq. 8")
    assert gen.leading_unit("std of the noise") == ("", "std of the noise")
    assert gen.paper_refs("Sec. 2.1.1 and Eqs. 4-8 (Figure 4).") == ["Sec. 2.1.1", "Eqs. 4-8", "Figure 4"]
