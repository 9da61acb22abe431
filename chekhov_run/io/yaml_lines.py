"""Small YAML documents read safely, with the line and column of every key and item.

The runtime's configuration files (robot descriptions) are a few dozen lines written by
hand, so this is PyYAML's safe composer and a walk over its nodes: no Python tags, no
duplicate keys, no alias expansion past :data:`MAX_NODES`. (The compiler's plan reader,
``chekhov_compile.plan.yaml_source``, hardens the same idea for plans of any size.)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import yaml

#: Field path of a node: mapping keys (str) and sequence indices (int), from the root.
Loc = tuple[str | int, ...]

#: Most nodes a document may expand to (aliases counted each time they are used).
MAX_NODES = 100_000


class YamlLinesError(ValueError):
    """The text is not a YAML document of plain data; says where (1-based line, column)."""

    def __init__(self, message: str, line: int | None = None, column: int | None = None):
        super().__init__(message)
        self.message, self.line, self.column = message, line, column


@dataclass(frozen=True)
class LocatedYaml:
    """A YAML document as plain data, with where each node was written.

    Attributes:
        data: the document as dicts, lists and scalars (None for an empty document).
        positions: 1-based (line, column) per field path; a mapping entry is located at its
            key, a sequence item at the item.
    """

    data: Any
    positions: dict[Loc, tuple[int, int]] = field(default_factory=dict)

    def position(self, loc: Loc) -> tuple[int, int]:
        """Return (line, column) of the node at ``loc``, or of its nearest located ancestor."""
        for end in range(len(loc), -1, -1):
            found = self.positions.get(tuple(loc[:end]))
            if found is not None:
                return found
        return (1, 1)


def format_loc(loc: Loc) -> str:
    """Return a field path as users read it: ``legs.left[4]``."""
    text = ""
    for part in loc:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text


def _mark(node: yaml.Node) -> tuple[int, int]:
    return node.start_mark.line + 1, node.start_mark.column + 1


def read_yaml(text: str) -> LocatedYaml:
    """Parse one YAML document of plain data, recording the position of every node.

    Args:
        text: the YAML source.

    Returns:
        The data and the positions of its keys and items.

    Raises:
        YamlLinesError: a syntax error, a tag that is not plain data, a duplicate key, a
            non-scalar key or a document of more than :data:`MAX_NODES` nodes.
    """
    loader = yaml.SafeLoader(text)
    try:
        root = loader.get_single_node()
        if root is None:
            return LocatedYaml(None)
        positions: dict[Loc, tuple[int, int]] = {(): _mark(root)}
        count = [0]

        def build(node: yaml.Node, loc: Loc, depth: int) -> Any:
            count[0] += 1
            if count[0] > MAX_NODES or depth > 50:
                raise YamlLinesError("the document is too large or too deeply nested", *_mark(node))
            if isinstance(node, yaml.SequenceNode):
                items = []
                for i, child in enumerate(node.value):
                    positions[(*loc, i)] = _mark(child)
                    items.append(build(child, (*loc, i), depth + 1))
                return items
            if isinstance(node, yaml.MappingNode):
                loader.flatten_mapping(node)  # `<<` merge keys, as SafeLoader does
                result: dict[Any, Any] = {}
                for key_node, value_node in node.value:
                    if not isinstance(key_node, yaml.ScalarNode):
                        raise YamlLinesError("a mapping key must be a scalar", *_mark(key_node))
                    key = loader.construct_object(key_node)
                    if key in result:
                        line = positions[(*loc, key)][0]
                        raise YamlLinesError(
                            f"duplicate key {key!r} (first given at line {line})",
                            *_mark(key_node),
                        )
                    positions[(*loc, key)] = _mark(key_node)
                    result[key] = build(value_node, (*loc, key), depth + 1)
                return result
            return loader.construct_object(node)

        return LocatedYaml(build(root, (), 0), positions)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = (None, None) if mark is None else (mark.line + 1, mark.column + 1)
        raise YamlLinesError(f"invalid YAML: {exc.problem or exc.context}", *where) from None
    except yaml.YAMLError as exc:
        raise YamlLinesError(f"invalid YAML: {exc}") from None
    finally:
        loader.dispose()
