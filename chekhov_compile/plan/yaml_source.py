"""Safe YAML loading that remembers the line and column of every node."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

import yaml

from chekhov_compile.exceptions import PlanIssue, YamlLoadError
from chekhov_compile.plan.text import show

#: Field path of a node: mapping keys (str) and sequence indices (int), from the root.
Loc = tuple[str | int, ...]

#: Most YAML nodes one document may expand to (aliases counted each time they are used),
#: so that an alias bomb ("billion laughs") becomes a clear error, not an exhausted memory.
MAX_NODES = 5_000_000
#: Deepest nesting of collections (a plan needs 6: ``activities[0].goal.vertices[0][0]``).
MAX_DEPTH = 100

# PyYAML follows YAML 1.1, where `1e-9` (no dot) is a string. Users write it as a number,
# so resolve floats the YAML 1.2 way; this matters for `control_period: 1e-4`.
_FLOAT_RE = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.X,
)


class _Loader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 floats; everything else is PyYAML's safe behaviour."""


# libyaml parses ~20x faster (a plan at the size limits: seconds instead of a minute);
# its error messages differ, so the pure-Python parser re-reads a file that fails.
_FastLoader: type[yaml.SafeLoader] = _Loader
if getattr(yaml, "__with_libyaml__", False):

    class _CLoader(yaml.CSafeLoader):
        """CSafeLoader with YAML 1.2 floats."""

    _FastLoader = _CLoader  # type: ignore[assignment]

for _cls in (_Loader, _FastLoader):  # the same class twice is harmless: idempotent
    # Replace (not add to) the float resolver: resolvers are tried in order, and the
    # inherited one would win for the forms both accept anyway.
    _cls.yaml_implicit_resolvers = {
        first: [(tag, regexp) for tag, regexp in resolvers if tag != "tag:yaml.org,2002:float"]
        for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
    }
    _cls.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_RE, list("-+0123456789."))


@dataclass
class YamlSource:
    """A YAML document turned into plain Python data, with where each node was written.

    Attributes:
        data: the document as dicts, lists and scalars (None for an empty document).
        positions: 1-based (line, column) per field path. A mapping entry is located at
            its key (where the field name is written), a sequence item at the item.
        issues: non-fatal problems found while loading (duplicate keys).
    """

    data: Any
    positions: dict[Loc, tuple[int, int]] = field(default_factory=dict)
    issues: list[PlanIssue] = field(default_factory=list)

    def position(self, loc: Loc) -> tuple[int, int] | None:
        """Return (line, column) of the node at ``loc``, or of its nearest located ancestor."""
        for end in range(len(loc), -1, -1):
            found = self.positions.get(loc[:end])
            if found is not None:
                return found
        return None


#: Mapping keys written bare in a field path; any other key is quoted: ``systems['a b']``.
_BARE_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-]*$")


def format_loc(loc: Loc) -> str:
    """Return a field path as users read it: ``activities[0].goal.vertices[2]``.

    A key that is not a plain name (empty, with spaces or control characters, or not
    text at all) is written quoted in brackets, ``systems['']``, so the path stays one
    line and says where it ends.
    """
    text = ""
    for part in loc:
        if isinstance(part, int) and not isinstance(part, bool):
            text += f"[{part}]"
        elif isinstance(part, str) and _BARE_KEY.match(part):
            text += f".{part}" if text else part
        else:
            text += f"[{show(part)}]"
    return text


def _mark(node: yaml.Node) -> tuple[int, int]:
    return node.start_mark.line + 1, node.start_mark.column + 1


def load_yaml(text: str) -> YamlSource:
    """Parse one YAML document safely, recording the position of every node.

    Only the safe YAML tags are accepted (no Python objects). Duplicate mapping keys are
    reported as issues (the first value is kept), merge keys (``<<``) and anchors work.

    Args:
        text: the YAML source.

    Returns:
        The data, the positions of its nodes and the non-fatal issues.

    Raises:
        YamlLoadError: on a syntax error, an unsupported tag, several documents, a
            recursive alias or a document expanding to more than ``MAX_NODES`` nodes.
    """
    loader: yaml.SafeLoader = _FastLoader(text)
    try:
        try:
            root = loader.get_single_node()
        except yaml.YAMLError as fast_error:
            if _FastLoader is _Loader:
                raise
            loader.dispose()
            loader = _Loader(text)  # same result, with PyYAML's own error messages
            try:
                root = loader.get_single_node()
            except RecursionError:
                # libyaml stops at 1000 nesting levels and says where; PyYAML recurses.
                raise fast_error from None
        if root is None:
            return YamlSource(data=None)
        builder = _Builder(loader)
        builder.positions[()] = _mark(root)
        data = builder.build(root, ())
        return YamlSource(data=data, positions=builder.positions, issues=builder.issues)
    except yaml.MarkedYAMLError as exc:
        raise YamlLoadError(_syntax_issue(exc)) from exc
    except yaml.reader.ReaderError as exc:
        raise YamlLoadError(_reader_issue(exc, text)) from exc
    except yaml.YAMLError as exc:
        raise YamlLoadError(PlanIssue("", f"invalid YAML: {exc}")) from exc
    except RecursionError as exc:
        raise YamlLoadError(PlanIssue("", "invalid YAML: nesting too deep")) from exc
    finally:
        loader.dispose()


def _reader_issue(exc: yaml.reader.ReaderError, text: str) -> PlanIssue:
    """A character YAML does not allow (NUL, most control characters), at its position."""
    position = exc.position if isinstance(exc.position, int) else 0
    line = text.count("\n", 0, position) + 1
    column = position - text.rfind("\n", 0, position)
    what = f"#x{exc.character:04x}" if isinstance(exc.character, int) else repr(exc.character)
    return PlanIssue("", f"invalid YAML: unacceptable character {what}: {exc.reason}", line, column)


def _syntax_issue(exc: yaml.MarkedYAMLError) -> PlanIssue:
    problem = exc.problem or "cannot parse"
    message = f"invalid YAML: {problem}"
    if exc.context:
        where = "" if exc.context_mark is None else f" at line {exc.context_mark.line + 1}"
        if exc.context.startswith("while "):
            message += f" ({exc.context}{where})"
        else:  # e.g. "expected a single document in the stream", then the problem
            message = f"invalid YAML: {exc.context}{where}, {problem}"
    mark = exc.problem_mark or exc.context_mark
    if mark is None:
        return PlanIssue("", message)
    return PlanIssue("", message, mark.line + 1, mark.column + 1)


_SURROGATE = re.compile("[\ud800-\udfff]")


def _text(node: yaml.ScalarNode, loc: Loc) -> str:
    r"""Return a text scalar, its escaped UTF-16 surrogate pairs joined into characters.

    A JSON habit, ``"\ud83d\ude00"``, gives two surrogates in PyYAML; a lone one is no
    character at all, cannot be written as UTF-8, and is refused here.
    """
    value: str = node.value
    if not _SURROGATE.search(value):
        return value
    joined = value.encode("utf-16", "surrogatepass").decode("utf-16", "replace")
    if "\ufffd" in joined and "\ufffd" not in value:
        lone = _SURROGATE.search(value)
        assert lone is not None
        raise YamlLoadError(
            PlanIssue(
                format_loc(loc),
                f"invalid text: a lone UTF-16 surrogate \\u{ord(lone.group()):04x} (half of "
                "an escaped pair); write the character itself or \\U followed by 8 hex digits",
                *_mark(node),
            )
        )
    return joined


class _Builder:
    """Turns composed YAML nodes into Python data while recording positions."""

    def __init__(self, loader: yaml.SafeLoader) -> None:
        self.loader = loader
        self.positions: dict[Loc, tuple[int, int]] = {}
        self.issues: list[PlanIssue] = []
        self.count = 0
        self.active: set[int] = set()  # ids of the collections being built: alias cycles

    def build(self, node: yaml.Node, loc: Loc) -> Any:
        self.count += 1
        if self.count > MAX_NODES:
            raise YamlLoadError(
                PlanIssue(
                    "",
                    f"the document expands to more than {MAX_NODES} YAML nodes (MAX_NODES); "
                    "check the aliases",
                )
            )
        if isinstance(node, yaml.ScalarNode):
            if node.tag == "tag:yaml.org,2002:str":
                # The common case, without PyYAML's per-node bookkeeping.
                return node.value if node.value.isascii() else _text(node, loc)
            try:
                return self.loader.construct_object(node, deep=True)
            except ValueError as exc:  # an integer of more than 4300 digits, for one
                raise YamlLoadError(
                    PlanIssue(
                        format_loc(loc),
                        f"invalid YAML value: {str(exc).split(';')[0]}",
                        *_mark(node),
                    )
                ) from exc
        if len(self.active) >= MAX_DEPTH:
            raise YamlLoadError(
                PlanIssue(
                    format_loc(loc),
                    f"invalid YAML: collections nested deeper than {MAX_DEPTH} levels (MAX_DEPTH)",
                    *_mark(node),
                )
            )
        if id(node) in self.active:
            raise YamlLoadError(PlanIssue(format_loc(loc), "recursive YAML alias", *_mark(node)))
        self.active.add(id(node))
        try:
            if isinstance(node, yaml.SequenceNode):
                return self._sequence(node, loc)
            if isinstance(node, yaml.MappingNode):
                return self._mapping(node, loc)
        finally:
            self.active.discard(id(node))
        raise YamlLoadError(PlanIssue(format_loc(loc), "unsupported YAML node", *_mark(node)))

    def _sequence(self, node: yaml.SequenceNode, loc: Loc) -> list[Any]:
        if node.tag not in ("tag:yaml.org,2002:seq",):
            # Safe tags such as !!set or !!omap: let PyYAML build them, pydantic rejects.
            return self.loader.construct_object(node, deep=True)
        items = []
        for index, child in enumerate(node.value):
            self.positions[(*loc, index)] = _mark(child)
            items.append(self.build(child, (*loc, index)))
        return items

    def _mapping(self, node: yaml.MappingNode, loc: Loc) -> Any:
        if node.tag == "tag:yaml.org,2002:set":
            # Its order depends on string hashing: `events: !!set {...}` would start the
            # plan at a different event from run to run.
            raise YamlLoadError(
                PlanIssue(
                    format_loc(loc), "a YAML !!set has no order: write a list [...]", *_mark(node)
                )
            )
        if node.tag != "tag:yaml.org,2002:map":
            return self.loader.construct_object(node, deep=True)
        # Resolves `<<` merge keys in place, the way SafeLoader does. Merged entries come
        # first; an explicit key of this mapping overrides a merged one (YAML merge rules).
        explicit = {id(key) for key, _ in node.value}
        self.loader.flatten_mapping(node)
        result: dict[Any, Any] = {}
        first_seen: dict[Any, tuple[tuple[int, int], bool]] = {}
        for key_node, value_node in node.value:
            key = self.build(key_node, loc)
            try:
                hash(key)
            except TypeError:
                raise YamlLoadError(
                    PlanIssue(format_loc(loc), "a mapping key must be a scalar", *_mark(key_node))
                ) from None
            where = _mark(key_node)
            is_explicit = id(key_node) in explicit
            if key in first_seen and first_seen[key][1] and is_explicit:
                line = first_seen[key][0][0]
                self.issues.append(
                    PlanIssue(
                        format_loc((*loc, key)),
                        f"duplicate key '{key}' (first given at line {line})",
                        *where,
                    )
                )
                continue
            first_seen[key] = (where, is_explicit)
            self.positions[(*loc, key)] = where
            result[key] = self.build(value_node, (*loc, key))
        return result
