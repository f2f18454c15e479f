"""The built wheel holds the whole namespace and the grammar (packaging cannot silently break)."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def installed_wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    # from a clean copy: setuptools reuses a checkout's build/ folder, which may still hold
    # modules the package list leaves out
    source = tmp_path_factory.mktemp("source") / "schemalang"
    shutil.copytree(
        ROOT,
        source,
        ignore=shutil.ignore_patterns(
            ".git", "build", "dist", "*.egg-info", ".venv", "__pycache__", "*_cache", "*.ckpt"
        ),
    )
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-w",
            str(out),
            str(source),
        ],
        check=True,
        capture_output=True,
        timeout=600,
    )
    wheels = list(out.glob("schemalang-*.whl"))
    assert len(wheels) == 1
    target = tmp_path_factory.mktemp("site")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "--target",
            str(target),
            str(wheels[0]),
        ],
        check=True,
        capture_output=True,
        timeout=600,
    )
    return target


def _python(site: Path, code: str, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(site))
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=cwd, timeout=120
    )


def test_wheel_has_namespace_and_grammar(installed_wheel, tmp_path):
    code = (
        "import schemalang, schemalang.solver, schemalang.envs\n"
        "from schemalang.grammar import grammar_text\n"
        f"assert schemalang.__file__.startswith({str(installed_wheel)!r}), schemalang.__file__\n"
        "assert 'start' in grammar_text()\n"
        "import gymnasium as gym\n"
        "assert 'SchemaBreakout/Standard-v0' in gym.registry\n"
    )
    result = _python(installed_wheel, code, tmp_path)
    assert result.returncode == 0, result.stderr


def test_wheel_runs_python_dash_m(installed_wheel, tmp_path):
    env = dict(os.environ, PYTHONPATH=str(installed_wheel))
    result = subprocess.run(
        [sys.executable, "-m", "schemalang", "--help"],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    assert "conformance" in result.stdout and "check" in result.stdout


def test_wheel_runs_the_cli(installed_wheel, tmp_path):
    result = _python(
        installed_wheel,
        "from schemalang.cli import main; raise SystemExit(main(['--version']))",
        tmp_path,
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("schemalang ")


def test_wheel_holds_every_module_of_the_source_tree(installed_wheel):
    """A subpackage missing from pyproject's list works in an editable install and is absent
    from a wheel (the agent and the variations were, until 2026-12-21)."""
    sources = {
        "schemalang": ROOT / "schemalang",
        "schemalang/solver": ROOT / "solver",
        "schemalang/envs": ROOT / "envs",
        "schemalang/grammar": ROOT / "grammar",
    }
    expected = {
        f"{package}/{path.relative_to(folder).as_posix()}"
        for package, folder in sources.items()
        for path in folder.rglob("*.py")
        if "__pycache__" not in path.parts
    }
    installed = {
        path.relative_to(installed_wheel).as_posix()
        for path in (installed_wheel / "schemalang").rglob("*.py")
    }
    assert expected - installed == set()
