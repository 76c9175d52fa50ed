"""Packaging: procgen/ is `simstairs.procgen` (no top-level `procgen` module, a PyPI name of
its own), and importing simstairs sets no environment variable."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Run in a fresh interpreter started outside the checkout: prints what it saw as JSON.
_PROBE = r"""
import importlib.util, json, os, sys
root = sys.argv[1]
root_on_path = False
spec = importlib.util.find_spec("simstairs")
if spec is None or not os.path.realpath(spec.origin).startswith(os.path.join(root, "")):
    sys.path.insert(0, root)  # not installed from this checkout: run it uninstalled
    root_on_path = True
root_on_path = root_on_path or any(os.path.abspath(p or os.curdir) == root for p in sys.path)
import simstairs
import simstairs.procgen
import simstairs.procgen.spec
import simstairs.cli
mujoco_by_cli = "mujoco" in sys.modules
import simstairs.config
import simstairs.sensor.render
print(json.dumps({
    "MUJOCO_GL": os.environ.get("MUJOCO_GL"),
    "root_on_path": root_on_path,
    "procgen_spec": importlib.util.find_spec("procgen") is not None,
    "procgen_in_modules": "procgen" in sys.modules,
    "mujoco_by_cli": mujoco_by_cli,
    "spec_file": simstairs.procgen.spec.__file__,
}))
"""


def _probe(tmp_path: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYTHONPATH")}
    out = subprocess.run([sys.executable, "-c", _PROBE, str(ROOT)], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_imports_leave_mujoco_gl_unset_and_install_no_procgen(tmp_path):
    seen = _probe(tmp_path)
    assert seen["MUJOCO_GL"] is None  # no import-time side effect on the environment
    assert not seen["mujoco_by_cli"]  # so the CLI can still choose the GL back end
    assert not seen["procgen_in_modules"]
    assert Path(seen["spec_file"]).resolve() == ROOT / "procgen" / "spec.py"
    if seen["root_on_path"]:
        pytest.skip("the repository root is on sys.path: its procgen/ folder is importable")
    assert not seen["procgen_spec"], "a top-level `procgen` module is importable"


def test_cli_sets_mujoco_gl_only_when_unset(monkeypatch, capsys):
    from simstairs.cli import main

    monkeypatch.delenv("MUJOCO_GL", raising=False)
    assert main(["view", "--cfg"]) == 0
    assert os.environ["MUJOCO_GL"] == "egl"
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    assert main(["view", "--cfg"]) == 0
    assert os.environ["MUJOCO_GL"] == "osmesa"  # the caller's choice stands
    capsys.readouterr()


def test_no_source_module_imports_top_level_procgen():
    bad = []
    for folder in ("simstairs", "procgen", "tests", "benchmarks"):
        for f in (ROOT / folder).rglob("*.py"):
            if f.is_relative_to(ROOT / "simstairs" / "procgen"):
                continue  # the symlink to procgen/
            for i, line in enumerate(f.read_text(encoding="utf-8").splitlines(), 1):
                s = line.strip()
                if s.startswith(("import procgen", "from procgen")):
                    bad.append(f"{f.relative_to(ROOT)}:{i}: {s}")
    assert not bad, "\n".join(bad)


def test_pyproject_packages_match_the_tree():
    """setuptools installs the listed packages only (a folder is not found by itself), with
    simstairs.procgen taken from procgen/; the symlink serves a checkout run uninstalled."""
    st = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert st["package-dir"] == {"simstairs.procgen": "procgen"}
    tree = {".".join(p.parent.relative_to(ROOT).parts)
            for p in (ROOT / "simstairs").rglob("__init__.py")
            if not p.is_relative_to(ROOT / "simstairs" / "procgen")}
    assert set(st["packages"]) == tree | {"simstairs.procgen"}
    assert not any(p == "procgen" or p.startswith("procgen.") for p in st["packages"])
    link = ROOT / "simstairs" / "procgen"
    assert link.is_symlink() and link.resolve() == ROOT / "procgen"


@pytest.mark.slow
def test_wheel_holds_simstairs_procgen_and_no_procgen(tmp_path):
    """A wheel built from a copy of the sources (no build isolation: the installed
    setuptools) has simstairs/procgen/*.py as files and no top-level procgen."""
    import shutil
    import zipfile

    pytest.importorskip("setuptools")
    src = tmp_path / "src"
    skip = shutil.ignore_patterns("__pycache__", "*.egg-info")
    for name in ("simstairs", "procgen"):
        shutil.copytree(ROOT / name, src / name, symlinks=True, ignore=skip)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    out = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps",
                          "--no-build-isolation", "-q", "-w", str(tmp_path), str(src)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    whl = zipfile.ZipFile(next(tmp_path.glob("simstairs-*.whl")))
    names = whl.namelist()
    assert "simstairs/procgen/__init__.py" in names and "simstairs/procgen/spec.py" in names
    assert not [n for n in names if n.startswith("procgen/")]
    top = [n for n in names if n.endswith("top_level.txt")]
    assert not top or whl.read(top[0]).split() == [b"simstairs"]
