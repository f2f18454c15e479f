"""Parsing schema files: Lark LALR with an inline transformer into :mod:`schemalang.nodes`.

A file that does not parse is re-parsed item by item (items start with a keyword at the start of
a line), so every syntax error in it is reported, not only the first.
"""

from __future__ import annotations

import re
import threading
from dataclasses import replace

from lark import Lark, Token, Transformer, v_args
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from schemalang import nodes as N
from schemalang.errors import Diagnostic, SchemaSyntaxError, diagnostic_at, source_lines
from schemalang.grammar import grammar_text

KEYWORDS = ("attribute", "action", "reward", "outside", "radius", "absence", "presence", "schema")
_ITEM_START = re.compile(r"^\s*(?:" + "|".join(KEYWORDS) + r")\b")

TERMINAL_NAMES = {
    "ATTRIBUTE": "'attribute'",
    "ACTION": "'action'",
    "REWARD": "'reward'",
    "OUTSIDE": "'outside'",
    "RADIUS": "'radius'",
    "ABSENCE": "'absence'",
    "PRESENCE": "'presence'",
    "SCHEMA": "'schema'",
    "NOT": "'not'",
    "NONE": "'none'",
    "NAME": "a name",
    "INT": "an integer",
    "NUMBER": "a number",
    "STRING": "a string",
    "COMMA": "','",
    "COLON": "':'",
    "ARROW": "'->'",
    "AMP": "'&'",
    "KEY": "an attribute",
    "OFFSET": "an offset @(dx,dy)",
    "EQUALS": "'='",
    "DOTDOT": "'..'",
    "LPAR": "'('",
    "RPAR": "')'",
    "LBRACKET": "'['",
    "RBRACKET": "']'",
    "$END": "end of file",
}


def _pos(token: Token) -> N.Pos:
    return N.Pos(token.line, token.column)


def _last_line(children) -> int:
    line = 0
    for child in children:
        if isinstance(child, Token):
            line = max(line, child.end_line or child.line)
        elif isinstance(child, tuple):
            line = max(line, _last_line(child))
        else:
            line = max(line, getattr(child, "end_line", 0))
    return line


def _offset(token: Token) -> N.Offset:
    dx, dy = str(token)[1:].strip()[1:-1].split(",")
    return int(dx), int(dy)


@v_args(inline=True)
class _Builder(Transformer):
    def start(self, *items):
        return list(items)

    def dimension(self, low, _dots=None, high=None):
        return N.Dimension(int(low), int(high if high is not None else low))

    def attribute_pattern(self, name, *rest):
        if name.type == "KEY":
            base, index = N.split_key(str(name))
            dims = tuple(N.Dimension(i, i) for i in index)
            return N.AttributePattern(base, dims, _pos(name), name.line)
        dims = tuple(d for d in rest if isinstance(d, N.Dimension))
        return N.AttributePattern(str(name), dims, _pos(name), _last_line((name, *rest)))

    def attribute_decl(self, keyword, *rest):
        patterns = tuple(p for p in rest if isinstance(p, N.AttributePattern))
        return N.AttributeDecl(patterns, pos=_pos(keyword), end_line=_last_line(rest))

    def action_decl(self, keyword, *rest):
        names = [t for t in rest if t.type == "NAME"]
        return N.ActionDecl(
            tuple(str(t) for t in names),
            pos=_pos(keyword),
            end_line=_last_line(rest),
            name_pos=tuple(_pos(t) for t in names),
        )

    def reward_decl(self, keyword, name, _eq, value):
        return N.RewardDecl(str(name), int(value), pos=_pos(keyword), end_line=value.line)

    def outside_decl(self, keyword, *rest):
        refs = tuple(r for r in rest if isinstance(r, N.AttributeRef))
        return N.OutsideDecl(refs, pos=_pos(keyword), end_line=_last_line((keyword, *rest)))

    def radius_decl(self, keyword, value):
        return N.RadiusDecl(int(value), pos=_pos(keyword), end_line=value.line)

    def derived_decl(self, keyword, ref, *rest):
        members = tuple(p for p in rest if isinstance(p, N.AttributePattern))
        return N.DerivedDecl(
            str(keyword), ref, members, pos=_pos(keyword), end_line=_last_line((ref, *rest))
        )

    def attribute_ref(self, token):
        if token.type == "KEY":
            name, index = N.split_key(str(token))
            return N.AttributeRef(name, index, _pos(token), token.line)
        return N.AttributeRef(str(token), None, _pos(token), token.line)

    def literal(self, ref, offset=None):
        if offset is None:
            return N.Literal(ref, N.ORIGIN, ref.pos, ref.end_line)
        return N.Literal(ref, _offset(offset), ref.pos, offset.line)

    def body(self, *children):
        return tuple(c for c in children if isinstance(c, N.Literal))

    def cell_head(self, *children):
        activate = not (isinstance(children[0], Token) and children[0].type == "NOT")
        rest = children if activate else children[1:]
        ref = rest[0]
        offset = _offset(rest[1]) if len(rest) > 1 else N.ORIGIN
        start = _pos(children[0]) if not activate else ref.pos
        return N.CellHead(ref, activate, offset, start, _last_line(children))

    def reward_head(self, keyword, name, offset=None):
        return N.RewardHead(
            str(name),
            _offset(offset) if offset is not None else None,
            _pos(keyword),
            _last_line((keyword, name, *([offset] if offset is not None else []))),
        )

    def metadata(self, *children):
        return tuple(c for c in children if isinstance(c, tuple) and len(c) == 2)

    def meta_item(self, name, _eq, value):
        if value.type == "INT":
            parsed: N.MetaValue = int(value)
        elif value.type == "NUMBER":
            parsed = float(value)
        elif value.type == "STRING":
            parsed = _unquote(str(value))
        else:
            parsed = str(value)
        return (str(name), parsed)

    def schema(self, keyword, name, *rest):
        # rest: [metadata] COLON body ARROW head
        metadata, rest = (rest[0], rest[1:]) if len(rest) == 5 else ((), rest)
        body, head = rest[1], rest[3]
        return N.Schema(str(name), body, head, metadata, pos=_pos(keyword), end_line=head.end_line)


def _unquote(text: str) -> str:
    return re.sub(r"\\(.)", r"\1", text[1:-1])


class _Comments:
    def __init__(self):
        self.found: list[Token] = []

    def __call__(self, token: Token) -> None:
        self.found.append(token)


_lock = threading.Lock()
_parser: Lark | None = None
_comments = _Comments()


def _lark() -> Lark:
    global _parser
    if _parser is None:
        _parser = Lark(
            grammar_text(),
            parser="lalr",
            transformer=_Builder(),
            maybe_placeholders=False,
            lexer_callbacks={"COMMENT": _comments},
        )
    return _parser


def _describe(error: UnexpectedInput) -> str:
    if isinstance(error, UnexpectedCharacters):
        if error.char == "@":
            return "malformed offset: write @(dx,dy) with two integers"
        if error.char == "[":
            return "malformed index: write name[i,j] with integers"
        return f"unexpected character {error.char!r}"
    expected_terminals = set(getattr(error, "expected", ()) or ())
    starts_item = {k.upper() for k in KEYWORDS}
    expected = sorted({TERMINAL_NAMES.get(t, t) for t in expected_terminals - starts_item})
    if expected_terminals & starts_item:
        expected.append("the next item")
    if isinstance(error, UnexpectedEOF):
        got = "end of file"
    else:
        token = error.token
        if token.type == "$END":
            got = "end of file"
        elif token.type == "LBRACKET":
            return "malformed index: write name[i,j] with integers"
        else:
            got = repr(str(token))
    hint = f"; expected {_or_list(expected)}" if expected else ""
    return f"unexpected {got}{hint}"


def _or_list(words: list[str]) -> str:
    return words[0] if len(words) == 1 else ", ".join(words[:-1]) + " or " + words[-1]


def _error_position(error: UnexpectedInput, text: str) -> tuple[int, int]:
    line, column = getattr(error, "line", -1), getattr(error, "column", -1)
    if (isinstance(error, UnexpectedToken) and error.token.type == "$END") or line in (-1, None):
        lines = source_lines(text)
        # point just after the last non-blank character
        for number in range(len(lines), 0, -1):
            stripped = lines[number - 1].split("#", 1)[0].rstrip()
            if stripped:
                return number, len(stripped) + 1
        return 1, 1
    return line, column


def _parse_raw(text: str) -> tuple[list, list[Token]]:
    with _lock:
        _comments.found = []
        items = _lark().parse(text)
        return items, list(_comments.found)


def parse(text: str, path: str | None = None, check: bool = True) -> N.Program:
    """Parse a schema file; with ``check`` (the default) also run the semantic checker.

    Raises :class:`SchemaSyntaxError` or :class:`SchemaSemanticError` with every diagnostic.
    """
    path = path or "<string>"
    try:
        items, comments = _parse_raw(text)
    except UnexpectedInput:
        raise SchemaSyntaxError(_all_syntax_errors(text, path)) from None
    program = _attach_comments(items, comments, text)
    if check:
        from schemalang.check import check_program
        from schemalang.errors import SchemaSemanticError

        diagnostics = check_program(program, path, text)
        if diagnostics:
            raise SchemaSemanticError(diagnostics)
    return program


def _all_syntax_errors(text: str, path: str) -> list[Diagnostic]:
    lines = [line + "\n" for line in text.split("\n")]
    lines[-1] = lines[-1][:-1]
    starts = [i for i, line in enumerate(lines) if _ITEM_START.match(line)]
    if not starts or starts[0] != 0:
        starts = [0, *starts]
    diagnostics = []
    for k, start in enumerate(starts):
        stop = starts[k + 1] if k + 1 < len(starts) else len(lines)
        chunk = "\n" * start + "".join(lines[start:stop])
        try:
            _parse_raw(chunk)
        except UnexpectedInput as error:
            line, column = _error_position(error, chunk)
            message = _describe(error)
            if stop < len(lines):  # the chunk ended where the next item begins
                message = message.replace("end of file", "end of item", 1)
            diagnostics.append(diagnostic_at(text, path, line, column, message))
    if not diagnostics:  # only the whole fails (should not happen): report it as a whole
        try:
            _parse_raw(text)
        except UnexpectedInput as error:
            line, column = _error_position(error, text)
            diagnostics.append(diagnostic_at(text, path, line, column, _describe(error)))
    return diagnostics


def _attach_comments(items: list, comments: list[Token], text: str) -> N.Program:
    if not comments:
        return N.Program(tuple(items))
    lines = source_lines(text)
    leading: dict[int, list[str]] = {}
    trailing: dict[int, str] = {}
    program_trailing: list[str] = []
    starts = [item.pos.line for item in items]
    for token in comments:
        line = token.line
        body = str(token)[1:]
        own_line = not lines[line - 1][: token.column - 1].strip()
        # the last item starting at or before this line
        inside = None
        for k in range(len(items) - 1, -1, -1):
            if starts[k] <= line:
                inside = k
                break
        if inside is not None and line <= items[inside].end_line:
            if not own_line and line == items[inside].end_line and inside not in trailing:
                trailing[inside] = body
            else:
                leading.setdefault(inside, []).append(body)
            continue
        following = next((k for k in range(len(items)) if starts[k] > line), None)
        if following is None:
            program_trailing.append(body)
        else:
            leading.setdefault(following, []).append(body)
    header: list[str] = []
    first = leading.get(0, [])
    if first and items:
        # Comments above the last blank line before the first item open the file as a whole.
        lines_before = [token.line for token in comments if token.line < starts[0]]
        blank = [n for n in range(starts[0] - 1, 0, -1) if not lines[n - 1].strip()]
        if blank:
            cut = sum(1 for line in lines_before if line < blank[0])
            header, leading[0] = first[:cut], first[cut:]
            if not leading[0]:
                del leading[0]
    attached = []
    for k, item in enumerate(items):
        if k in leading or k in trailing:
            item = replace(item, comments=N.Comments(tuple(leading.get(k, ())), trailing.get(k)))
        attached.append(item)
    return N.Program(tuple(attached), tuple(program_trailing), tuple(header))
