"""The canonical printer: one layout for every program, so ``fmt`` output is stable and diffable.

``parse(dumps(p)) == p`` for every program, and ``dumps(parse(text))`` is idempotent.
"""

from __future__ import annotations

from schemalang import nodes as N

MAX_WIDTH = 100
INDENT = "    "


def offset_text(offset: N.Offset) -> str:
    return "" if offset == N.ORIGIN else f"@({offset[0]},{offset[1]})"


def literal_text(literal: N.Literal) -> str:
    return literal.key + offset_text(literal.offset)


def head_text(head: N.Head) -> str:
    if isinstance(head, N.RewardHead):
        return f"reward {head.name}" + (offset_text(head.offset) if head.offset else "")
    text = head.ref.key + offset_text(head.offset)
    return text if head.activate else f"not {text}"


def _meta_value(value: N.MetaValue) -> str:
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        text = repr(value)
        return text if "." in text else f"{value:.17e}"  # the grammar's numbers need a '.'

    if value.isidentifier() and value not in ("not", "none") and not _is_keyword(value):
        return value
    escaped = value.replace("\\", "\\\\").replace('"', '\\"')
    return f'"{escaped}"'


def _is_keyword(word: str) -> bool:
    from schemalang.parser import KEYWORDS

    return word in KEYWORDS


def _dimension_text(dim: N.Dimension) -> str:
    return str(dim.low) if dim.low == dim.high else f"{dim.low}..{dim.high}"


def _pattern_text(pattern: N.AttributePattern) -> str:
    if not pattern.dims:
        return pattern.name
    return f"{pattern.name}[{', '.join(_dimension_text(d) for d in pattern.dims)}]"


def schema_lines(schema: N.Schema) -> list[str]:
    meta = ""
    if schema.metadata:
        meta = " (" + ", ".join(f"{k}={_meta_value(v)}" for k, v in schema.metadata) + ")"
    opening = f"schema {schema.name}{meta}:"
    body = [literal_text(lit) for lit in schema.body]
    head = head_text(schema.head)
    one_line = f"{opening} {' & '.join(body)} -> {head}" if body else f"{opening} -> {head}"
    trailing = f"  #{schema.comments.trailing}" if schema.comments.trailing is not None else ""
    if len(one_line) <= MAX_WIDTH:
        return [one_line + trailing]
    # Too long: the body on indented lines, filled up to the width, '&' opening each new line.
    lines = [opening]
    current = INDENT
    for k, text in enumerate(body):
        piece = text if k == 0 else f" & {text}"
        if k and len(current) + len(piece) > MAX_WIDTH:
            lines.append(current)
            current, piece = INDENT, f"& {text}"
        current += piece
    arrow = f" -> {head}"
    if len(current) + len(arrow) > MAX_WIDTH and current.strip():
        lines.append(current)
        current, arrow = INDENT, f"-> {head}"
    lines.append(current + arrow + trailing)
    return lines


def declaration_text(item: N.Declaration) -> str:
    if isinstance(item, N.AttributeDecl):
        return "attribute " + ", ".join(_pattern_text(p) for p in item.patterns)
    if isinstance(item, N.ActionDecl):
        return "action " + ", ".join(item.names)
    if isinstance(item, N.RewardDecl):
        return f"reward {item.name} = {item.value:+d}"
    if isinstance(item, N.OutsideDecl):
        return "outside " + (", ".join(a.key for a in item.attributes) or "none")
    if isinstance(item, N.RadiusDecl):
        return f"radius {item.radius}"
    if isinstance(item, N.DerivedDecl):
        members = ", ".join(_pattern_text(p) for p in item.of)
        return f"{item.kind} {item.attribute.key}" + (f": {members}" if members else "")
    raise TypeError(f"not a declaration: {item!r}")


def dumps(program: N.Program) -> str:
    """The canonical text of a program."""
    out: list[str] = [f"#{c}" for c in program.header]
    if program.header:
        out.append("")
    previous: N.Item | None = None
    for item in program.items:
        is_schema = isinstance(item, N.Schema)
        if previous is not None and (
            is_schema != isinstance(previous, N.Schema) or (item.comments.leading and is_schema)
        ):
            out.append("")
        out.extend(f"#{c}" for c in item.comments.leading)
        if is_schema:
            out.extend(schema_lines(item))
        else:
            trailing = item.comments.trailing
            out.append(declaration_text(item) + (f"  #{trailing}" if trailing is not None else ""))
        previous = item
    if program.trailing_comments:
        if out:
            out.append("")
        out.extend(f"#{c}" for c in program.trailing_comments)
    return "\n".join(out) + "\n" if out else ""
