import gzip
import json
import subprocess
import sys

import pytest
from schemalang.envs import constants as C
from schemalang.envs.conformance import load_trace_file, replay

from schemalang.errors import InputError


def test_every_trace_matches_step_for_step(traces_path):
    trace_file = load_trace_file(traces_path)
    assert len(trace_file.traces) == 210
    failures = [r.describe() for r in map(replay, trace_file.traces) if not r.match]
    assert failures == []


def test_the_header_paddle_tables_are_ours(traces_path):
    header = load_trace_file(traces_path).header
    for config in header["configurations"].values():
        width = config["effective_params"]["paddle_shape"][0]
        for radius, table in config["paddle_response_function"].items():
            assert list(C.paddle_response(width, int(radius))) == table
    for radius, table in header["velocity_tables"]["tables"].items():
        assert [list(v) for v in C.VELOCITIES[int(radius)]] == table


def test_cli_reports_per_variant_and_total(traces_path):
    result = subprocess.run(
        [sys.executable, "-m", "schemalang", "conformance", str(traces_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[-1] == "210/210 traces match"
    assert "MiniBreakout: 30/30 traces match" in lines


def test_cli_exits_1_and_names_the_first_difference(tmp_path, traces_path):
    with gzip.open(traces_path, "rt") as handle:
        header, first = handle.readline(), json.loads(handle.readline())
    first["steps"][5]["paddle"][0] += 1
    broken = tmp_path / "broken.jsonl"
    broken.write_text(header + json.dumps(first) + "\n")
    result = subprocess.run(
        [sys.executable, "-m", "schemalang", "conformance", "--json", str(broken)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 1
    report = json.loads(result.stdout)
    assert report["match"] == 0 and report["total"] == 1
    assert report["failures"][0]["step"] == 6 and report["failures"][0]["field"] == "paddle"


@pytest.mark.parametrize("content", ["", "not json\n", '{"format": "other"}\n'])
def test_unreadable_trace_files(tmp_path, content):
    path = tmp_path / "bad.jsonl"
    path.write_text(content)
    with pytest.raises(InputError):
        load_trace_file(path)
