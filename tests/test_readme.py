"""The README's library example runs and prints what the README says it prints."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_library_example_prints_its_comment():
    text = (ROOT / "README.md").read_text()
    code = re.search(r"## Library use\s+```python\n(.*?)```", text, re.S).group(1)
    path = re.search(r'read_cloud\("([^"]+)"', code).group(1)
    if not (ROOT / path).is_file():
        pytest.skip(f"{path} is absent (the shared/realdata folder beside the repo)")
    said = json.loads(re.search(r"print\(json\.dumps\(out\)\)\s*# (\{.*\})", code).group(1))
    run = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout.strip().splitlines()[-1]) == said


def test_readme_is_a_users_page():
    text = (ROOT / "README.md").read_text()
    assert len(text) <= 15000
    assert "session" not in text.lower()
    assert text.count("```bash") >= 2  # the two set-up-and-go commands


def test_no_source_file_cites_a_document_outside_the_repository():
    outside = re.compile(r"DESIGN\.md|DESIGN §|PERF-NOTES|SENSOR-NOTES|shared/DESIGN")
    hits = [f"{p.relative_to(ROOT)}:{i}" for folder in ("simstairs", "procgen", "conf", "tests")
            for p in (ROOT / folder).rglob("*") if p.suffix in (".py", ".yaml")
            and p.name != "test_readme.py"
            for i, line in enumerate(p.read_text().splitlines(), 1) if outside.search(line)]
    assert not hits
    assert (ROOT / "docs" / "design.md").is_file()
