"""The schema language's syntax tree: frozen dataclasses, built by the parser or in code.

Source positions (``pos``, ``end_line``) are kept for diagnostics but take no part in equality,
so ``parse(dumps(program)) == program`` compares meaning and comments only.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Pos:
    """1-based line and column of a node's first character."""

    line: int
    column: int


def _pos() -> Pos | None:
    return field(default=None, compare=False, repr=False)


def _end() -> int:
    return field(default=0, compare=False, repr=False)


@dataclass(frozen=True)
class Comments:
    """Comments attached to an item: full lines before it, and one at the end of its last line."""

    leading: tuple[str, ...] = ()
    trailing: str | None = None


Offset = tuple[int, int]
ORIGIN: Offset = (0, 0)
_KEY = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?:\[([+-]?\d+(?:,[+-]?\d+)*)\])?$")


def attribute_key(name: str, index: tuple[int, ...] | None) -> str:
    """The canonical name of an attribute: ``ball``, ``paddle[3,0]``."""
    if index is None:
        return name
    return f"{name}[{','.join(str(i) for i in index)}]"


def split_key(key: str) -> tuple[str, tuple[int, ...] | None]:
    """Inverse of :func:`attribute_key`; raises ValueError on a malformed key."""
    match = _KEY.match(key.replace(" ", "").replace("\t", ""))
    if not match:
        raise ValueError(f"not an attribute name: {key!r}")
    name, index = match.groups()
    return name, tuple(int(i) for i in index.split(",")) if index else None


@dataclass(frozen=True)
class Dimension:
    """One index range of a family, ``low..high`` inclusive (``low == high``: a single value)."""

    low: int
    high: int

    def values(self) -> range:
        return range(self.low, self.high + 1)


@dataclass(frozen=True)
class AttributePattern:
    """A declared attribute (``ball``) or family (``paddle[0..22, 0..3]``)."""

    name: str
    dims: tuple[Dimension, ...] = ()
    pos: Pos | None = _pos()
    end_line: int = _end()

    def keys(self) -> list[str]:
        if not self.dims:
            return [self.name]
        return [
            attribute_key(self.name, combo)
            for combo in itertools.product(*(d.values() for d in self.dims))
        ]


@dataclass(frozen=True)
class AttributeRef:
    """A use of an attribute: a plain name or a family member with its index."""

    name: str
    index: tuple[int, ...] | None = None
    pos: Pos | None = _pos()
    end_line: int = _end()

    @property
    def key(self) -> str:
        return attribute_key(self.name, self.index)

    @classmethod
    def of(cls, key: str) -> AttributeRef:
        name, index = split_key(key)
        return cls(name, index)


@dataclass(frozen=True)
class Literal:
    """A precondition: ``ref`` holds at the cell ``offset`` = (dx, dy) from the target (y up).

    An action in a body is a literal naming a declared action, with no index and no offset.
    """

    ref: AttributeRef
    offset: Offset = ORIGIN
    pos: Pos | None = _pos()
    end_line: int = _end()

    @property
    def key(self) -> str:
        return self.ref.key

    @classmethod
    def of(cls, key: str, dx: int = 0, dy: int = 0) -> Literal:
        return cls(AttributeRef.of(key), (dx, dy))


@dataclass(frozen=True)
class CellHead:
    """Activate (or, with ``activate=False``, deactivate) an attribute at the target cell."""

    ref: AttributeRef
    activate: bool = True
    offset: Offset = ORIGIN  # anything but (0, 0) is an error the checker reports
    pos: Pos | None = _pos()
    end_line: int = _end()


@dataclass(frozen=True)
class RewardHead:
    """Predict a reward; rewards are global, so an offset is an error."""

    name: str
    offset: Offset | None = None
    pos: Pos | None = _pos()
    end_line: int = _end()


Head = CellHead | RewardHead
MetaValue = int | float | str


@dataclass(frozen=True)
class Schema:
    """``schema NAME (metadata): literal & ... -> head``."""

    name: str
    body: tuple[Literal, ...]
    head: Head
    metadata: tuple[tuple[str, MetaValue], ...] = ()
    comments: Comments = Comments()
    pos: Pos | None = _pos()
    end_line: int = _end()

    @classmethod
    def build(
        cls,
        name: str,
        head: str,
        body: list[Literal] | tuple[Literal, ...],
        action: str | None = None,
        metadata: dict[str, MetaValue] | None = None,
    ) -> Schema:
        """Build a schema in code; ``head`` is ``"a"``, ``"not a"`` or ``"reward r"``."""
        words = head.split()
        if len(words) == 2 and words[0] == "reward":
            parsed_head: Head = RewardHead(words[1])
        elif len(words) == 2 and words[0] == "not":
            parsed_head = CellHead(AttributeRef.of(words[1]), activate=False)
        elif len(words) == 1:
            parsed_head = CellHead(AttributeRef.of(words[0]))
        else:
            raise ValueError(f"head must be 'a', 'not a' or 'reward r', got {head!r}")
        literals = tuple(body) + ((Literal(AttributeRef(action)),) if action else ())
        return cls(name, literals, parsed_head, tuple((metadata or {}).items()))

    def meta(self, key: str, default: MetaValue | None = None) -> MetaValue | None:
        return dict(self.metadata).get(key, default)


@dataclass(frozen=True)
class AttributeDecl:
    patterns: tuple[AttributePattern, ...]
    comments: Comments = Comments()
    pos: Pos | None = _pos()
    end_line: int = _end()


@dataclass(frozen=True)
class ActionDecl:
    names: tuple[str, ...]
    comments: Comments = Comments()
    pos: Pos | None = _pos()
    end_line: int = _end()
    name_pos: tuple[Pos, ...] = field(default=(), compare=False, repr=False)


@dataclass(frozen=True)
class RewardDecl:
    name: str
    value: int
    comments: Comments = Comments()
    pos: Pos | None = _pos()
    end_line: int = _end()


@dataclass(frozen=True)
class OutsideDecl:
    """The attributes that read as true at every cell beyond the screen edge (none by default)."""

    attributes: tuple[AttributeRef, ...] = ()
    comments: Comments = Comments()
    pos: Pos | None = _pos()
    end_line: int = _end()


@dataclass(frozen=True)
class RadiusDecl:
    """The largest |dx| and |dy| a body literal may use."""

    radius: int
    comments: Comments = Comments()
    pos: Pos | None = _pos()
    end_line: int = _end()


@dataclass(frozen=True)
class DerivedDecl:
    """An attribute the network computes at t+1 from its members in the same cell, so that no
    schema sets it: ``absence e: ...`` holds exactly where none of them does (every attribute
    that is not derived when none are listed), such as ``empty``; ``presence p: ...`` exactly
    where any of them does, such as ``brick_pixel``."""

    kind: str  # "absence" or "presence"
    attribute: AttributeRef
    of: tuple[AttributePattern, ...] = ()
    comments: Comments = Comments()
    pos: Pos | None = _pos()
    end_line: int = _end()


Declaration = AttributeDecl | ActionDecl | RewardDecl | OutsideDecl | RadiusDecl | DerivedDecl
Item = Declaration | Schema


@dataclass(frozen=True)
class Program:
    """A schema file: declarations and schemas in source order, with the file's own comments."""

    items: tuple[Item, ...] = ()
    trailing_comments: tuple[str, ...] = ()
    header: tuple[str, ...] = ()  # comments opening the file, set apart by a blank line

    @property
    def schemas(self) -> list[Schema]:
        return [i for i in self.items if isinstance(i, Schema)]

    def attributes(self) -> list[str]:
        """Every declared attribute name, families expanded, in declaration order."""
        return [
            key
            for item in self.items
            if isinstance(item, AttributeDecl)
            for pattern in item.patterns
            for key in pattern.keys()  # noqa: SIM118 (a method, not a dict)
        ]

    def actions(self) -> list[str]:
        return [n for i in self.items if isinstance(i, ActionDecl) for n in i.names]

    def rewards(self) -> dict[str, int]:
        return {i.name: i.value for i in self.items if isinstance(i, RewardDecl)}

    def outside(self) -> list[str]:
        return [a.key for i in self.items if isinstance(i, OutsideDecl) for a in i.attributes]

    def derived(self) -> list[tuple[str, str, list[str]]]:
        """(kind, attribute, member attributes) of each derived attribute, in order."""
        return [
            (i.kind, i.attribute.key, [k for p in i.of for k in p.keys()])  # noqa: SIM118
            for i in self.items
            if isinstance(i, DerivedDecl)
        ]

    def radius(self) -> int | None:
        radii = [i.radius for i in self.items if isinstance(i, RadiusDecl)]
        return radii[0] if radii else None

    def with_schemas(self, schemas: list[Schema] | tuple[Schema, ...]) -> Program:
        """The same declarations with ``schemas`` in place of the current ones."""
        declarations = tuple(i for i in self.items if not isinstance(i, Schema))
        return Program(declarations + tuple(schemas), self.trailing_comments, self.header)
