import json
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from lark import Lark
from schemalang.grammar import grammar_text

import schemalang
from schemalang import nodes as N
from schemalang.cli import main
from schemalang.errors import SchemalangError, SchemaSemanticError, SchemaSyntaxError
from schemalang.parser import KEYWORDS, parse
from schemalang.printer import dumps

FIXTURES = sorted((Path(__file__).parent / "fixtures").glob("*.schema"))
EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.schema"))


def test_grammar_builds_in_strict_mode():
    Lark(grammar_text(), parser="lalr", strict=True)


@pytest.mark.parametrize("path", FIXTURES + EXAMPLES, ids=lambda p: p.name)
def test_fixture_round_trip(path):
    program = schemalang.load(path)
    text = dumps(program)
    again = parse(text)
    assert again == program
    assert dumps(again) == text


def test_all_features_are_understood():
    program = schemalang.load(Path(__file__).parent / "fixtures" / "all_features.schema")
    assert program.header == (
        " A fixture that uses every feature of the language.",
        " It is parsed, checked, printed and re-parsed by the tests.",
    )
    assert program.attributes()[:4] == ["empty", "wall", "part[0,0]", "part[0,1]"]
    assert "colour[7]" in program.attributes() and len(program.attributes()) == 2 + 6 + 1 + 9
    assert program.actions() == ["stay", "push"]
    assert program.rewards() == {"gain": 1, "loss": -2}
    assert program.outside() == ["wall"] and program.radius() == 2
    ((kind, key, members),) = program.derived()
    assert (kind, key, members[:3]) == ("absence", "empty", ["wall", "part[0,0]", "part[0,1]"])
    appear, vanish, pushed, paid, fined, wide = program.schemas
    assert dict(appear.metadata) == {
        "support": 12,
        "weight": 0.25,
        "note": "two words",
        "source": "learner",
    }
    assert appear.comments.leading == (" An activation schema with metadata of every type.",)
    assert appear.body[0] == N.Literal.of("part[0,0]", -1, 0)
    assert vanish.head == N.CellHead(N.AttributeRef("part", (0, 0)), activate=False)
    assert vanish.comments.trailing == " a deactivation"
    assert pushed.body[-1] == N.Literal(N.AttributeRef("push"))
    assert paid.head == N.RewardHead("gain")
    assert fined.comments.leading == (" a comment inside a schema moves above it",)
    assert len(wide.body) == 7
    assert program.trailing_comments == (" trailing remark",)
    text = dumps(program)
    assert "# a comment inside a schema moves above it\nschema fined:" in text


def test_building_programs_in_code():
    schema = N.Schema.build(
        "s1",
        "not ball",
        [N.Literal.of("ball"), N.Literal.of("moving[1,1]", 0, 0)],
        action="left",
        metadata={"support": 3},
    )
    program = N.Program(
        (
            N.AttributeDecl(
                (
                    N.AttributePattern("ball"),
                    N.AttributePattern("moving", (N.Dimension(-1, 1), N.Dimension(-1, 1))),
                )
            ),
            N.ActionDecl(("noop", "left")),
            schema,
        )
    )
    text = dumps(program)
    assert "schema s1 (support=3): ball & moving[1,1] & left -> not ball" in text
    assert parse(text) == program


# ----------------------------------------------------------------- generated round trips
NAMES = st.from_regex(r"[a-z][a-z0-9_]{0,6}", fullmatch=True).filter(
    lambda n: n not in KEYWORDS and n not in ("not", "none")
)
SMALL = st.integers(-3, 3)


@st.composite
def programs(draw) -> N.Program:
    names = draw(st.lists(NAMES, min_size=3, max_size=8, unique=True))
    plain, family, action, reward = names[0], names[1], names[2], names[3:4]
    decls: list = [
        N.AttributeDecl(
            (
                N.AttributePattern(plain),
                N.AttributePattern(family, (N.Dimension(-1, 1), N.Dimension(0, 2))),
            )
        )
    ]
    decls.append(N.ActionDecl((action,)))
    for r in reward:
        decls.append(N.RewardDecl(r, draw(st.sampled_from([-1, 1, 5]))))
    if draw(st.booleans()):
        decls.append(N.OutsideDecl((N.AttributeRef(plain),) if draw(st.booleans()) else ()))
    if draw(st.booleans()):
        decls.append(N.RadiusDecl(draw(st.integers(0, 5))))
    if draw(st.booleans()):
        kind = draw(st.sampled_from(["absence", "presence"]))
        members = (N.AttributePattern(family, (N.Dimension(0, 1), N.Dimension(1, 1))),)
        members = members if kind == "presence" or draw(st.booleans()) else ()
        decls.append(N.DerivedDecl(kind, N.AttributeRef(plain), members))
    comment = st.one_of(st.none(), st.from_regex(r"[ a-z0-9#,.()]{0,20}", fullmatch=True))
    keys = [plain] + [f"{family}[{i},{j}]" for i in (-1, 0, 1) for j in (0, 1, 2)]
    schemas = []
    for k in range(draw(st.integers(0, 5))):
        body = [
            N.Literal.of(draw(st.sampled_from(keys)), draw(SMALL), draw(SMALL))
            for _ in range(draw(st.integers(0, 14)))
        ]
        if draw(st.booleans()):
            body.append(N.Literal(N.AttributeRef(action)))
        kind = draw(st.sampled_from(["on", "off", "reward"] if reward else ["on", "off"]))
        target = draw(st.sampled_from(keys))
        head = {
            "on": target,
            "off": f"not {target}",
            "reward": f"reward {reward[0]}" if reward else "",
        }[kind]
        meta = draw(
            st.dictionaries(
                NAMES,
                st.one_of(
                    st.integers(-1000, 1000),
                    st.floats(allow_nan=False, allow_infinity=False, width=32),
                    st.text(st.characters(codec="ascii", exclude_characters="\n\r"), max_size=8),
                ),
                max_size=3,
            )
        )
        schema = N.Schema.build(f"s{k}", head, body, metadata=meta)
        lead = draw(st.lists(comment.filter(lambda c: c is not None), max_size=2))
        schema = N.Schema(
            schema.name,
            schema.body,
            schema.head,
            schema.metadata,
            N.Comments(tuple(lead), draw(comment)),
        )
        schemas.append(schema)
    order = draw(st.permutations(decls + schemas)) if draw(st.booleans()) else decls + schemas
    return N.Program(tuple(order))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(programs())
def test_generated_programs_round_trip(program):
    text = dumps(program)
    again = parse(text, check=False)
    assert again == program
    assert dumps(again) == text


# ------------------------------------------------------------------------- diagnostics
BASE = "attribute a, f[0..2]\naction go, wait\nreward r = +1\nradius 2\n"


@pytest.mark.parametrize(
    ("source", "line", "column", "message"),
    [
        ("schema s a -> a", 5, 10, "unexpected 'a'; expected '(' or ':'"),
        ("schema s: a -> ", 5, 15, "unexpected end of file"),
        ("schema s: a & -> a", 5, 15, "unexpected '->'"),
        ("schema s: a $ b -> a", 5, 13, "unexpected character '$'"),
        ("schema s: a@(1) -> a", 5, 12, "malformed offset: write @(dx,dy)"),
        ("schema s: f[x] -> a", 5, 12, "malformed index"),
        ("schema s: q -> a", 5, 11, "unknown attribute 'q'"),
        ("schema s: a -> q", 5, 16, "unknown attribute 'q'"),
        ("schema s: a -> reward q", 5, 16, "unknown reward 'q'"),
        ("schema s: a -> reward a", 5, 16, "'a' is an attribute, not a reward"),
        ("schema s: a -> r", 5, 16, "'r' is a reward: write '-> reward r'"),
        ("schema s: -> a", 5, 1, "schema 's' has an empty body"),
        ("schema s: a & go & wait -> a", 5, 20, "has two actions"),
        ("schema s: a & a -> a", 5, 15, "literal a is repeated"),
        ("schema s: a@(3,0) -> a", 5, 11, "beyond the declared radius 2"),
        ("schema s: a -> reward r@(1,0)", 5, 16, "a reward head has no cell offset"),
        ("schema s: a -> a@(1,0)", 5, 16, "the head is at the target cell"),
        ("schema s: go@(1,0) -> a", 5, 11, "action 'go' takes no cell offset"),
        ("schema s: f -> a", 5, 11, "'f' is a family: give an index"),
        ("schema s: f[5] -> a", 5, 11, "f[5] is outside the declared range"),
        ("schema s: f[0,0] -> a", 5, 11, "'f' takes 1 index(es), got 2"),
        ("schema s: a[1] -> a", 5, 11, "'a' is not a family"),
        ("schema s: a -> go", 5, 16, "'go' is an action"),
        ("schema s: a -> a\nschema s: a -> a", 6, 1, "duplicate schema name 's' (first on line 5)"),
        ("attribute a", 5, 11, "attribute 'a' is declared twice"),
        ("action go", 5, 8, "action 'go' is declared twice"),
        ("reward r = -1", 5, 1, "reward 'r' is declared twice"),
        ("reward z = 0", 5, 1, "has value 0"),
        ("radius 3", 5, 1, "'radius' is declared twice"),
        ("action a", 5, 8, "'a' is both an attribute and an action"),
        ("outside q", 5, 9, "unknown attribute 'q'"),
        ("absence q", 5, 9, "unknown attribute 'q'"),
        ("absence a\npresence a: f[0]", 6, 1, "a is derived twice"),
        ("absence a\nschema s: a -> not a", 6, 16, "a is derived (absence)"),
        ("absence a: f[0], q", 5, 18, "unknown attribute 'q'"),
        ("absence a: f[1], a", 5, 18, "a is derived: it cannot be a member"),
        ("presence a", 5, 1, "'presence a' needs its members"),
        ("presence a: f[0..5]", 5, 13, "f[3] is outside the declared range"),
    ],
)
def test_broken_inputs(source, line, column, message):
    text = BASE + source + "\n"
    with pytest.raises(SchemalangError) as caught:
        parse(text, "broken.schema")
    diagnostics = caught.value.diagnostics
    assert any(
        d.line == line and d.column == column and message in d.message for d in diagnostics
    ), [d.format() for d in diagnostics]
    rendered = diagnostics[0].format()
    assert rendered.startswith("broken.schema:") and "^" in rendered.splitlines()[-1]


def test_every_syntax_error_of_a_file_is_reported():
    text = BASE + "schema s: a -> \nschema t: a -> a\nschema u a -> a\nschema v: a $ -> a\n"
    with pytest.raises(SchemaSyntaxError) as caught:
        parse(text, "f.schema")
    lines = [d.line for d in caught.value.diagnostics]
    assert lines == [5, 7, 8]
    assert "end of item" in caught.value.diagnostics[0].message


def test_every_semantic_error_of_a_file_is_reported():
    text = BASE + "schema s: q -> a\nschema t: a -> z\nschema t: a -> a\n"
    with pytest.raises(SchemaSemanticError) as caught:
        parse(text, "f.schema")
    assert [d.line for d in caught.value.diagnostics] == [5, 6, 7]


MUTATIONS = st.lists(
    st.tuples(
        st.sampled_from(["insert", "delete", "replace"]),
        st.integers(0, 10**6),
        st.sampled_from([*'():&@[]-><=,.#\n ab0123456789+"', "schema", "not", "->"]),
    ),
    min_size=1,
    max_size=4,
)
SEED_TEXTS = [p.read_text() for p in FIXTURES]


def mutate(text: str, mutations) -> str:
    """Apply (insert | delete | replace, position, piece) edits to ``text``."""
    for kind, where, piece in mutations:
        k = where % (len(text) + 1)
        cut = 0 if kind == "insert" else len(piece)
        text = text[:k] + ("" if kind == "delete" else piece) + text[k + cut :]
    return text


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(SEED_TEXTS), MUTATIONS)
def test_fuzzed_files_raise_only_our_errors(text, mutations):
    text = mutate(text, mutations)
    try:
        program = parse(text, "fuzz.schema")
    except (SchemaSyntaxError, SchemaSemanticError) as error:
        assert error.diagnostics
        for d in error.diagnostics:
            assert d.line >= 1 and d.column >= 1
        return
    assert parse(dumps(program)) == program


def test_check_cli_never_prints_a_traceback(tmp_path, capsys):
    bad = tmp_path / "bad.schema"
    bad.write_text("attribute a\nschema s: a & ( -> a\nschema t: b -> a\n")
    good = tmp_path / "good.schema"
    good.write_text("attribute a\nschema s: a -> not a\n")
    assert main(["check", str(good)]) == 0
    assert main(["check", str(bad), str(good)]) == 3
    err = capsys.readouterr().err
    assert f"{bad}:2:15:" in err and "Traceback" not in err
    assert main(["check", "--json", str(bad), str(tmp_path / "missing.schema")]) == 3
    report = json.loads(capsys.readouterr().out)
    assert report["files"][0]["ok"] is False and report["files"][1]["diagnostics"][0]["line"] == 1
    binary = tmp_path / "binary.schema"
    binary.write_bytes(b"\xff\xfe\x00attribute")
    result = subprocess.run(
        [sys.executable, "-m", "schemalang", "check", str(binary)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 3 and "Traceback" not in result.stderr


def test_fmt_cli_in_place_check_and_diff(tmp_path, capsys):
    path = tmp_path / "m.schema"
    messy = "# keep me\nattribute   a ,b\nschema s :a&b@( 1 , 0 )->not a # end\n"
    path.write_text(messy)
    assert main(["fmt", "--check", str(path)]) == 1
    assert path.read_text() == messy
    assert main(["fmt", "--diff", str(path)]) == 1
    assert "+schema s: a & b@(1,0) -> not a  # end" in capsys.readouterr().out
    assert main(["fmt", str(path)]) == 0
    formatted = path.read_text()
    assert formatted == "# keep me\nattribute a, b\n\nschema s: a & b@(1,0) -> not a  # end\n"
    assert main(["fmt", "--check", str(path)]) == 0
    path.write_text("schema broken")
    assert main(["fmt", str(path)]) == 3
    assert path.read_text() == "schema broken"


def test_dump_is_atomic_and_load_reads_it(tmp_path):
    program = parse("attribute a\nschema s: a -> not a\n")
    target = tmp_path / "out.schema"
    schemalang.dump(program, target)
    assert schemalang.load(target) == program
    assert [p.name for p in tmp_path.iterdir()] == ["out.schema"]


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(SEED_TEXTS), MUTATIONS)
def test_check_cli_on_fuzzed_files_exits_0_or_3_without_traceback(text, mutations):
    import contextlib
    import io
    import tempfile

    text = mutate(text, mutations)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "fuzz.schema"
        path.write_text(text)
        err, out = io.StringIO(), io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            code = main(["check", str(path)])
    assert code in (0, 3)
    assert "Traceback" not in err.getvalue()
