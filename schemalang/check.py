"""The semantic checker: every problem of a parsed program, each as a positioned diagnostic."""

from __future__ import annotations

from schemalang import nodes as N
from schemalang.errors import Diagnostic, diagnostic_at


class _Report:
    def __init__(self, path: str, text: str):
        self.path, self.text = path, text
        self.diagnostics: list[Diagnostic] = []

    def error(self, pos: N.Pos | None, message: str) -> None:
        line, column = (pos.line, pos.column) if pos is not None else (1, 1)
        self.diagnostics.append(diagnostic_at(self.text, self.path, line, column, message))


def check_program(program: N.Program, path: str = "<string>", text: str = "") -> list[Diagnostic]:
    """All diagnostics of ``program`` (empty when it is valid), in source order."""
    report = _Report(path, text)
    attributes, families = _declared_attributes(program, report)
    actions = _declared_actions(program, report)
    rewards = _declared_rewards(program, report)
    _check_name_clashes(program, attributes, families, actions, report)
    radius = _single(program, N.RadiusDecl, "radius", report)
    if radius is not None and radius.radius < 0:
        report.error(radius.pos, f"radius must be >= 0, got {radius.radius}")
    outside = _single(program, N.OutsideDecl, "outside", report)
    if outside is not None:
        for ref in outside.attributes:
            _check_ref(ref, attributes, families, report)
    derived = _check_derived(program, attributes, families, report)
    names: dict[str, N.Schema] = {}
    for schema in program.schemas:
        if schema.name in names:
            first = names[schema.name].pos
            where = f" (first on line {first.line})" if first else ""
            report.error(schema.pos, f"duplicate schema name {schema.name!r}{where}")
        else:
            names[schema.name] = schema
        _check_schema(schema, attributes, families, actions, rewards, radius, report)
        head = schema.head
        if isinstance(head, N.CellHead) and head.ref.key in derived:
            report.error(
                head.pos,
                f"{head.ref.key} is derived ({derived[head.ref.key]}): the network computes it, "
                "so no schema may set it",
            )
    report.diagnostics.sort(key=lambda d: (d.line, d.column))
    return report.diagnostics


def _check_derived(program: N.Program, attributes, families, report: _Report) -> dict[str, str]:
    """The derived attributes (attribute -> kind); a member may not be derived itself."""
    decls = [i for i in program.items if isinstance(i, N.DerivedDecl)]
    derived: dict[str, str] = {}
    for decl in decls:
        key = decl.attribute.key
        if key in derived:
            report.error(decl.pos, f"{key} is derived twice")
        elif _check_ref(decl.attribute, attributes, families, report):
            derived[key] = decl.kind
        if decl.kind == "presence" and not decl.of:
            report.error(decl.pos, f"'presence {key}' needs its members: presence {key}: m1, m2")
    for decl in decls:
        for pattern in decl.of:
            for member in pattern.keys():  # noqa: SIM118 (a method, not a dict)
                name, index = N.split_key(member)
                ref = N.AttributeRef(name, index, pattern.pos, pattern.end_line)
                if not _check_ref(ref, attributes, families, report):
                    break
                if member in derived:
                    report.error(pattern.pos, f"{member} is derived: it cannot be a member")
                    break
    return derived


def _single(program: N.Program, kind: type, word: str, report: _Report):
    found = [i for i in program.items if isinstance(i, kind)]
    for extra in found[1:]:
        report.error(
            extra.pos,
            f"'{word}' is declared twice (first on line {found[0].pos.line})"
            if found[0].pos
            else f"'{word}' is declared twice",
        )
    return found[0] if found else None


def _declared_attributes(program: N.Program, report: _Report):
    attributes: set[str] = set()
    families: dict[str, N.AttributePattern] = {}
    plain: dict[str, N.AttributePattern] = {}
    for item in program.items:
        if not isinstance(item, N.AttributeDecl):
            continue
        for pattern in item.patterns:
            for dim in pattern.dims:
                if dim.low > dim.high:
                    report.error(
                        pattern.pos, f"empty range {dim.low}..{dim.high} in {pattern.name!r}"
                    )
            seen = families if pattern.dims else plain
            other = plain if pattern.dims else families
            if pattern.name in other:
                report.error(
                    pattern.pos,
                    f"{pattern.name!r} is declared both as an attribute and as a family",
                )
            if pattern.name in seen and not pattern.dims:
                report.error(pattern.pos, f"attribute {pattern.name!r} is declared twice")
                continue
            if pattern.dims and pattern.name in families:
                if len(families[pattern.name].dims) != len(pattern.dims):
                    report.error(
                        pattern.pos,
                        f"family {pattern.name!r} is declared with different numbers of indices",
                    )
                    continue
                overlap = set(pattern.keys()) & attributes
                if overlap:
                    report.error(pattern.pos, f"attribute {sorted(overlap)[0]} is declared twice")
            seen.setdefault(pattern.name, pattern)
            attributes.update(pattern.keys())
    family_dims = {name: len(p.dims) for name, p in families.items()}
    return attributes, family_dims


def _declared_actions(program: N.Program, report: _Report) -> set[str]:
    actions: set[str] = set()
    for item in program.items:
        if isinstance(item, N.ActionDecl):
            for k, name in enumerate(item.names):
                pos = item.name_pos[k] if k < len(item.name_pos) else item.pos
                if name in actions:
                    report.error(pos, f"action {name!r} is declared twice")
                actions.add(name)
    return actions


def _declared_rewards(program: N.Program, report: _Report) -> set[str]:
    rewards: set[str] = set()
    for item in program.items:
        if isinstance(item, N.RewardDecl):
            if item.name in rewards:
                report.error(item.pos, f"reward {item.name!r} is declared twice")
            if item.value == 0:
                report.error(item.pos, f"reward {item.name!r} has value 0; use a non-zero value")
            rewards.add(item.name)
    return rewards


def _check_name_clashes(program, attributes, families, actions, report) -> None:
    plain = {a for a in attributes if "[" not in a} | set(families)
    for item in program.items:
        if isinstance(item, N.ActionDecl):
            for k, name in enumerate(item.names):
                if name in plain:
                    pos = item.name_pos[k] if k < len(item.name_pos) else item.pos
                    report.error(pos, f"{name!r} is both an attribute and an action")
        if isinstance(item, N.RewardDecl) and (item.name in plain or item.name in actions):
            report.error(
                item.pos, f"reward {item.name!r} reuses the name of an attribute or action"
            )


def _check_ref(ref: N.AttributeRef, attributes, families, report: _Report) -> bool:
    if ref.key in attributes:
        return True
    if ref.name in families:
        if ref.index is None:
            report.error(
                ref.pos,
                f"{ref.name!r} is a family: give an index, e.g. {ref.name}"
                f"[{','.join(['0'] * families[ref.name])}]",
            )
        elif len(ref.index) != families[ref.name]:
            report.error(
                ref.pos, f"{ref.name!r} takes {families[ref.name]} index(es), got {len(ref.index)}"
            )
        else:
            report.error(ref.pos, f"{ref.key} is outside the declared range of {ref.name!r}")
        return False
    if ref.index is None and ref.name + "[" in {a[: len(ref.name) + 1] for a in attributes}:
        report.error(ref.pos, f"unknown attribute {ref.key!r}")
        return False
    if ref.index is not None and ref.name in attributes:
        report.error(ref.pos, f"attribute {ref.name!r} is not a family; it takes no index")
        return False
    report.error(ref.pos, f"unknown attribute {ref.key!r}")
    return False


def _check_schema(schema, attributes, families, actions, rewards, radius, report) -> None:
    if not schema.body:
        report.error(schema.pos, f"schema {schema.name!r} has an empty body")
    seen: dict[tuple[str, N.Offset], N.Literal] = {}
    action_literals = []
    for literal in schema.body:
        ref = literal.ref
        if ref.index is None and ref.name in actions:
            action_literals.append(literal)
            if literal.offset != N.ORIGIN:
                report.error(literal.pos, f"action {ref.name!r} takes no cell offset")
        else:
            _check_ref(ref, attributes, families, report)
            if (
                radius is not None
                and max(abs(literal.offset[0]), abs(literal.offset[1])) > radius.radius
            ):
                report.error(
                    literal.pos,
                    f"offset {literal.offset} is beyond the declared radius {radius.radius}",
                )
        key = (literal.key, literal.offset)
        if key in seen:
            report.error(
                literal.pos,
                f"literal {literal.key}"
                f"{'' if literal.offset == N.ORIGIN else '@' + str(literal.offset)} "
                "is repeated",
            )
        seen[key] = literal
    for extra in action_literals[1:]:
        report.error(extra.pos, f"schema {schema.name!r} has two actions; at most one is allowed")
    head = schema.head
    if isinstance(head, N.RewardHead):
        if head.name not in rewards:
            if head.name in attributes:
                report.error(
                    head.pos,
                    f"{head.name!r} is an attribute, not a reward; "
                    f"write '-> {head.name}' for a cell head",
                )
            else:
                report.error(head.pos, f"unknown reward {head.name!r}")
        if head.offset is not None:
            report.error(head.pos, "a reward is global: a reward head has no cell offset")
    else:
        if head.ref.index is None and head.ref.name in rewards:
            report.error(
                head.pos, f"{head.ref.name!r} is a reward: write '-> reward {head.ref.name}'"
            )
        elif head.ref.index is None and head.ref.name in actions:
            report.error(head.pos, f"{head.ref.name!r} is an action; a head must be an attribute")
        else:
            _check_ref(head.ref, attributes, families, report)
        if head.offset != N.ORIGIN:
            report.error(
                head.pos, "the head is at the target cell; put offsets on the body literals"
            )
