"""docs/performance.md's generated tables (experiments/performance_tables.py) are what the
committed benchmark JSON gives, and every JSON a row cites is committed. No simulation."""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def load_generator():
    spec = importlib.util.spec_from_file_location("performance_tables",
                                                  ROOT / "experiments" / "performance_tables.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def test_the_committed_page_is_what_the_json_gives(capsys):
    assert load_generator().main(["--check"]) == 0, capsys.readouterr().out[-2000:]


def test_every_cited_json_is_committed():
    text = (ROOT / "docs" / "performance.md").read_text()
    cited = set(re.findall(r"(?:docs/bench|experiments/results)/[\w./-]+\.json", text))
    missing = sorted(c for c in cited if not (ROOT / c).exists())
    assert not missing, missing
