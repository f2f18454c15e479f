from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture
def traces_path() -> Path:
    return DATA / "schema_games_traces.jsonl.gz"
