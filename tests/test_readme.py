import re

from tests.conftest import ROOT


def test_ci_runs_the_readme_test_command():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    command = re.search(r"TEST_COMMAND='(.+)'", ci).group(1)
    assert command in readme


def test_readme_and_docs_python_blocks_run(monkeypatch):
    monkeypatch.chdir(ROOT)
    for page in ("README.md", "docs/language.md"):
        text = (ROOT / page).read_text()
        blocks = re.findall(r"```python\n(.*?)```", text, re.S)
        assert blocks, page
        for block in blocks:
            exec(compile(block, page, "exec"), {})


def test_docs_example_schema_is_valid():
    import schemalang

    text = (ROOT / "docs" / "language.md").read_text()
    example = re.search(r"```\n(# Two rules.*?)```", text, re.S).group(1)
    program = schemalang.parse(example, "docs/language.md")
    assert len(program.schemas) == 3
