import subprocess
import sys

from schemalang import __version__
from schemalang.cli import main


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "schemalang", *args], capture_output=True, text=True, timeout=120
    )


def test_version():
    result = run_cli("--version")
    assert result.returncode == 0
    assert result.stdout.strip() == f"schemalang {__version__}"


def test_help_lists_every_subcommand_with_one_line():
    result = run_cli("--help")
    assert result.returncode == 0
    for command in ("rollout", "scene", "conformance"):
        assert command in result.stdout
    assert "exit codes" in result.stdout


def test_unknown_subcommand_is_a_usage_error():
    result = run_cli("no-such-command")
    assert result.returncode == 2
    assert "invalid choice" in result.stderr


def test_no_subcommand_prints_help_and_exits_2(capsys):
    assert main([]) == 2
    assert "usage" in capsys.readouterr().err


def test_user_error_has_no_traceback_but_debug_shows_it():
    result = run_cli("rollout", "no-such-env")
    assert result.returncode == 2
    assert result.stderr.startswith("schemalang: error: unknown environment 'no-such-env'")
    assert "Traceback" not in result.stderr
    debug = run_cli("--debug", "rollout", "no-such-env")
    assert debug.returncode == 2
    assert "Traceback" in debug.stderr


def test_unreadable_file_is_an_input_error(tmp_path):
    result = run_cli("conformance", str(tmp_path / "missing.jsonl"))
    assert result.returncode == 3
    assert "Traceback" not in result.stderr


def test_a_missing_file_is_named_first_as_in_every_input_error(tmp_path, capsys):
    missing = tmp_path / "missing.schema"
    assert main(["play", str(missing), "standard"]) == 3
    assert capsys.readouterr().err == f"schemalang: error: {missing}: No such file or directory\n"
