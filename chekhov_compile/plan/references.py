"""Cross-reference checks of a plan: unique names, known events and systems, successors.

They work on raw (unvalidated) data too, so that they are reported together with the
structural errors, each at its own position: malformed parts are skipped, since
structural validation reports them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from chekhov_compile.plan.limits import MAX_ACTIVITIES, MAX_CONSTRAINTS, MAX_EVENTS
from chekhov_compile.plan.text import did_you_mean, list_names
from chekhov_compile.plan.yaml_source import Loc

#: A problem found: the field path and the message.
Problem = tuple[Loc, str]


@dataclass(frozen=True)
class _Names:
    """What a plan defines, read from raw data; None where that part is unusable.

    Attributes:
        events: event name -> index of its first listing; None when ``events`` is not a
            list, or is empty or oversized (reported as such: checking names against it
            would only repeat that once per reference).
        systems: the ``systems`` mapping; None when it is not a mapping.
        activities: (index, activity) of each activity that is a mapping; none when
            ``activities`` is not a list or is oversized.
        records: activity name -> index of its first definition.
    """

    events: dict[str, int] | None
    systems: Mapping[str, Any] | None
    activities: list[tuple[int, Mapping[str, Any]]]
    records: dict[str, int]


def _first_indices(named: list[tuple[int, Any]]) -> dict[str, int]:
    """Map each name (str) to the index where it first appears."""
    first: dict[str, int] = {}
    for index, name in named:
        if isinstance(name, str):
            first.setdefault(name, index)
    return first


def _names(data: Mapping[str, Any]) -> _Names:
    raw_events = data.get("events")
    events = None
    if isinstance(raw_events, list) and 0 < len(raw_events) <= MAX_EVENTS:
        events = _first_indices(list(enumerate(raw_events)))
    raw_systems = data.get("systems", {})
    raw_activities = data.get("activities", [])
    activities: list[tuple[int, Mapping[str, Any]]] = []
    if isinstance(raw_activities, list) and len(raw_activities) <= MAX_ACTIVITIES:
        activities = [(i, a) for i, a in enumerate(raw_activities) if isinstance(a, Mapping)]
    return _Names(
        events=events,
        systems=raw_systems if isinstance(raw_systems, Mapping) else None,
        activities=activities,
        records=_first_indices([(i, a.get("name")) for i, a in activities]),
    )


def _is_name(value: Any, known: Mapping[str, Any] | None) -> bool:
    """Whether ``value`` is a name (text) defined in ``known`` (any name when None)."""
    return isinstance(value, str) and (known is None or value in known)


def _unknown(kind: str, plural: str, name: str, known: Mapping[str, Any]) -> str:
    if not known:
        return f"unknown {kind} '{name}'; the plan has no {plural}"
    hint = did_you_mean(name, known) if len(known) > 20 else ""
    return f"unknown {kind} '{name}'{hint}; {plural} are: {list_names(known)}"


def _event_reference(names: _Names, loc: Loc, name: Any) -> list[Problem]:
    """Return the problem of a reference to an unknown event, if it is one."""
    if names.events is not None and isinstance(name, str) and name not in names.events:
        return [(loc, _unknown("event", "events", name, names.events))]
    return []


def _event_problems(data: Mapping[str, Any], names: _Names) -> list[Problem]:
    """Duplicate event names."""
    if names.events is None:
        return []
    return [
        (("events", index), f"duplicate event '{name}' (also events[{names.events[name]}])")
        for index, name in enumerate(data["events"])
        if isinstance(name, str) and names.events[name] != index
    ]


def _activity_problems(names: _Names) -> list[Problem]:
    """Duplicate activity names, unknown systems and events, activity by activity."""
    problems: list[Problem] = []
    for index, activity in names.activities:
        name = activity.get("name")
        if isinstance(name, str) and names.records[name] != index:
            problems.append(
                (
                    ("activities", index, "name"),
                    f"duplicate activity '{name}' (also activities[{names.records[name]}])",
                )
            )
        system = activity.get("system")
        if names.systems is not None and isinstance(system, str) and system not in names.systems:
            problems.append(
                (
                    ("activities", index, "system"),
                    _unknown("system", "systems", system, names.systems),
                )
            )
        problems += _event_reference(names, ("activities", index, "start"), activity.get("start"))
        problems += _event_reference(names, ("activities", index, "finish"), activity.get("finish"))
    return problems


def _successor_problems(names: _Names) -> tuple[list[Problem], dict[int, int]]:
    """Check every ``next``: a known other activity, same system, starting at the finish.

    Returns:
        The problems, and the links that passed: activity index -> successor index. Each
        activity has at most one successor and one predecessor in them.
    """
    problems: list[Problem] = []
    by_index = dict(names.activities)
    predecessor: dict[str, int] = {}
    successor: dict[int, int] = {}
    for index, activity in names.activities:
        target = activity.get("next")
        if not isinstance(target, str):
            continue
        loc: Loc = ("activities", index, "next")
        name = activity.get("name")
        if target not in names.records:
            problems.append((loc, _unknown("activity", "activities", target, names.records)))
            continue
        if target == name:
            problems.append((loc, f"activity '{target}' cannot be its own successor"))
            continue
        other = by_index[names.records[target]]
        # An unknown or malformed system or event is reported already; comparing it would
        # only add a second message about the same typo.
        known_systems = _is_name(other.get("system"), names.systems) and _is_name(
            activity.get("system"), names.systems
        )
        known_finish = _is_name(activity.get("finish"), names.events) and isinstance(
            other.get("start"), str
        )
        if known_systems and other.get("system") != activity.get("system"):
            problems.append(
                (
                    loc,
                    f"successor '{target}' runs on system '{other.get('system')}', but a "
                    f"successor must run on this activity's system '{activity.get('system')}'",
                )
            )
        elif known_finish and other.get("start") != activity.get("finish"):
            problems.append(
                (
                    loc,
                    f"successor '{target}' starts at event '{other.get('start')}', but a "
                    f"successor must start at this activity's finish event "
                    f"'{activity.get('finish')}'",
                )
            )
        elif target in predecessor:
            first = predecessor[target]
            problems.append(
                (
                    loc,
                    f"activity '{target}' already has predecessor "
                    f"'{by_index[first].get('name')}' (activities[{first}]); an activity has "
                    "at most one predecessor",
                )
            )
        else:
            predecessor[target] = index
            successor[index] = names.records[target]
    return problems, successor


def _cycle_problems(names: _Names, successor: Mapping[int, int]) -> list[Problem]:
    """Successor cycles, each reported once, at its first activity."""
    # Each activity has at most one successor and one predecessor here, so the chains
    # are paths or simple cycles.
    by_index = dict(names.activities)
    problems: list[Problem] = []
    seen: set[int] = set()
    for index, _ in names.activities:
        if index in seen or index not in successor:
            continue
        chain = [index]
        members = {index}
        current = index
        while current in successor and successor[current] not in members:
            current = successor[current]
            chain.append(current)
            members.add(current)
        seen |= members
        if current in successor and successor[current] == index:
            cycle = [str(by_index[i].get("name")) for i in [*chain, index]]
            problems.append(
                (("activities", min(chain), "next"), "successor cycle: " + " -> ".join(cycle))
            )
    return problems


def _constraint_problems(data: Mapping[str, Any], names: _Names) -> list[Problem]:
    """Constraints between unknown events."""
    raw_constraints = data.get("constraints", [])
    if not isinstance(raw_constraints, list) or len(raw_constraints) > MAX_CONSTRAINTS:
        return []
    problems: list[Problem] = []
    for index, constraint in enumerate(raw_constraints):
        if isinstance(constraint, Mapping):
            problems += _event_reference(
                names, ("constraints", index, "from"), constraint.get("from")
            )
            problems += _event_reference(names, ("constraints", index, "to"), constraint.get("to"))
    return problems


def _contingent_links(data: Mapping[str, Any], names: _Names) -> list[tuple[int, str, str]]:
    """(index, from, to) of each contingent constraint between known events."""
    raw_constraints = data.get("constraints", [])
    if not isinstance(raw_constraints, list) or len(raw_constraints) > MAX_CONSTRAINTS:
        return []
    return [
        (index, c["from"], c["to"])
        for index, c in enumerate(raw_constraints)
        if isinstance(c, Mapping)
        and c.get("contingent") is True
        and _is_name(c.get("from"), names.events)
        and _is_name(c.get("to"), names.events)
    ]


def _contingent_problems(data: Mapping[str, Any], names: _Names) -> list[Problem]:
    """Contingent links: one per contingent event, not the start, no activity finish, no cycle."""
    links = _contingent_links(data, names)
    problems: list[Problem] = []
    events = data.get("events")
    start = events[0] if names.events is not None and isinstance(events, list) else None
    finishes: dict[str, tuple[int, str]] = {}  # contingent event -> (constraint, from)
    for index, source, target in links:
        loc: Loc = ("constraints", index, "to")
        if target == start:
            problems.append(
                (
                    loc,
                    f"the plan's start event '{target}' cannot be contingent: it happens at "
                    "time 0, when the executive starts the plan",
                )
            )
        elif target in finishes:
            problems.append(
                (
                    loc,
                    f"event '{target}' is already the contingent event of "
                    f"constraints[{finishes[target][0]}]; an event can finish one contingent "
                    "link only",
                )
            )
        else:
            finishes[target] = (index, source)
    for index, activity in names.activities:
        finish = activity.get("finish")
        if isinstance(finish, str) and finish in finishes:
            problems.append(
                (
                    ("activities", index, "finish"),
                    f"activity '{activity.get('name')}' finishes at '{finish}', the "
                    f"contingent event of constraints[{finishes[finish][0]}] that the world "
                    "schedules; an activity must finish at an event the executive controls "
                    f"(finish it at an event of its own and constrain that event against "
                    f"'{finish}')",
                )
            )
    # Each contingent event finishes one link here, so following the links backwards from
    # one is a path that either reaches an executable event or closes a cycle.
    reported: set[str] = set()
    for event in finishes:
        chain = [event]
        while chain[-1] in finishes and finishes[chain[-1]][1] not in chain:
            chain.append(finishes[chain[-1]][1])
        last = chain[-1]
        if last not in finishes or last in reported:
            continue
        cycle = chain[chain.index(finishes[last][1]) :]
        reported.update(cycle)
        first = min(finishes[e][0] for e in cycle)
        forward = cycle[::-1]  # each event is the activation of the next one's link
        begin = forward.index(next(finishes[e][1] for e in cycle if finishes[e][0] == first))
        forward = [*forward[begin:], *forward[:begin]]
        text = " => ".join([*forward, forward[0]])
        problems.append(
            (
                ("constraints", first, "contingent"),
                f"contingent links form a cycle: {text}; a chain of "
                "contingent links must start at an event the executive schedules",
            )
        )
    return problems


def _frames(data: Mapping[str, Any]) -> tuple[list[tuple[int, Mapping[str, Any]]], dict[str, int]]:
    """Return the footholds that are mappings (index, foothold) and name -> first index."""
    raw = data.get("footholds", [])
    if not isinstance(raw, list) or len(raw) > MAX_EVENTS:
        return [], {}
    footholds = [(i, f) for i, f in enumerate(raw) if isinstance(f, Mapping)]
    return footholds, _first_indices([(i, f.get("name")) for i, f in footholds])


def _axis(names: _Names, activity: Mapping[str, Any]) -> str | None:
    """The axis of an activity's system; None when it has none or is unknown."""
    system = activity.get("system")
    if names.systems is None or not isinstance(system, str):
        return None
    found = names.systems.get(system)
    axis = found.get("axis") if isinstance(found, Mapping) else None
    return axis if isinstance(axis, str) else None


def _foothold_problems(data: Mapping[str, Any], names: _Names) -> list[Problem]:
    """Footholds: unique names and landings, known events, swings, frames, chains across them.

    An activity's frame is the index of its ``foothold`` (−1: none). A foothold's swing
    activities finish at its landing, on systems with an axis, in the frame of the
    landing before it; an activity with an axis whose successor is in another frame ends
    at that frame's landing, one frame before it (its goal is widened by that region).
    """
    footholds, index = _frames(data)
    problems: list[Problem] = []
    by_index = dict(names.activities)
    frame: dict[int, int] = {}  # activity index -> frame (-1: none)
    for position, activity in names.activities:
        named = activity.get("foothold")
        loc: Loc = ("activities", position, "foothold")
        if named is None:
            frame[position] = -1
        elif isinstance(named, str) and named not in index:
            problems.append((loc, _unknown("foothold", "footholds", named, index)))
        elif isinstance(named, str):
            frame[position] = index[named]
            system = activity.get("system")
            if _is_name(system, names.systems) and _axis(names, activity) is None:
                problems.append(
                    (
                        loc,
                        f"activity '{activity.get('name')}' has a foothold, but its system "
                        f"'{system}' has no axis (a system without one never moves with a "
                        "landing): give the system an axis, or drop the foothold",
                    )
                )
    landings: dict[str, int] = {}
    swung: dict[str, int] = {}
    for position, foothold in footholds:
        name = foothold.get("name")
        if isinstance(name, str) and index[name] != position:
            problems.append(
                (
                    ("footholds", position, "name"),
                    f"duplicate foothold '{name}' (also footholds[{index[name]}])",
                )
            )
        landing = foothold.get("landing")
        problems += _event_reference(names, ("footholds", position, "landing"), landing)
        if isinstance(landing, str):
            if landing in landings:
                problems.append(
                    (
                        ("footholds", position, "landing"),
                        f"event '{landing}' is already the landing of "
                        f"footholds[{landings[landing]}]; each foothold lands at its own event",
                    )
                )
            landings.setdefault(landing, position)
        swing = foothold.get("swing")
        if not isinstance(swing, list):
            continue
        for at, target in enumerate(swing):
            loc = ("footholds", position, "swing", at)
            if not isinstance(target, str):
                continue
            if target not in names.records:
                problems.append((loc, _unknown("activity", "activities", target, names.records)))
                continue
            if target in swung:
                problems.append(
                    (
                        loc,
                        f"activity '{target}' is already a swing of footholds[{swung[target]}]; "
                        "an activity swings for one landing",
                    )
                )
                continue
            swung[target] = position
            member = names.records[target]
            activity = by_index[member]
            finish = activity.get("finish")
            known = _is_name(landing, names.events)
            if known and isinstance(finish, str) and finish != landing:
                problems.append(
                    (
                        loc,
                        f"swing activity '{target}' finishes at '{finish}', not at the "
                        f"landing event '{landing}': a swing's goal is the landing",
                    )
                )
            elif _is_name(activity.get("system"), names.systems) and _axis(names, activity) is None:
                problems.append(
                    (
                        loc,
                        f"swing activity '{target}' runs on system '{activity.get('system')}', "
                        "which has no axis; a swing moves the foot along x or y (give the "
                        "system `axis: x` or `axis: y`)",
                    )
                )
            elif member in frame and frame[member] != position - 1:
                wanted = (
                    "no foothold (the plan's start frame)"
                    if position == 0
                    else f"foothold: {_foothold_name(footholds, position - 1)}"
                )
                problems.append(
                    (
                        loc,
                        f"swing activity '{target}' must be in the frame of the landing "
                        f"before this one: {wanted}",
                    )
                )
    landing_of = {p: f.get("landing") for p, f in footholds}
    for position, activity in names.activities:
        target = activity.get("next")
        if not isinstance(target, str) or target not in names.records or position not in frame:
            continue
        successor = names.records[target]
        if successor not in frame or frame[successor] == frame[position]:
            continue
        if _axis(names, activity) is None:
            continue
        ahead = frame[successor]
        loc = ("activities", position, "next")
        finish = activity.get("finish")
        if ahead != frame[position] + 1:
            problems.append(
                (
                    loc,
                    f"successor '{target}' is in the frame of footholds[{ahead}], but a chain "
                    f"may cross one landing only: '{activity.get('name')}' must be in the frame "
                    "of the landing before it",
                )
            )
        elif ahead >= 0 and isinstance(finish, str) and finish != landing_of.get(ahead):
            problems.append(
                (
                    loc,
                    f"successor '{target}' is in the frame of footholds[{ahead}], so "
                    f"'{activity.get('name')}' must finish at its landing "
                    f"'{landing_of.get(ahead)}', not at '{finish}'",
                )
            )
    return problems


def _foothold_name(footholds: list[tuple[int, Mapping[str, Any]]], position: int) -> str:
    """The name of the foothold at ``position`` (as written), for messages."""
    return str(dict(footholds).get(position, {}).get("name", f"footholds[{position}]"))


def reference_problems(data: Any) -> list[Problem]:
    """Check names and references of plan-shaped data; return (field path, message) pairs.

    Works on raw (unvalidated) data too: malformed parts are skipped, since structural
    validation reports them. Checks unique event and activity names, that activities and
    constraints name known events and systems, the successor (`next`) rules, and the
    contingent links' (one link per contingent event, never the plan's start, never an
    activity's finish, no cycles of links), and the footholds' (:func:`_foothold_problems`).

    Args:
        data: a mapping shaped like a plan (from YAML, or ``Plan.model_dump(by_alias=True)``).

    Returns:
        The problems found, in document order.
    """
    if not isinstance(data, Mapping):
        return []
    names = _names(data)
    successor_problems, successor = _successor_problems(names)
    return [
        *_event_problems(data, names),
        *_activity_problems(names),
        *successor_problems,
        *_cycle_problems(names, successor),
        *_constraint_problems(data, names),
        *_contingent_problems(data, names),
        *_foothold_problems(data, names),
    ]
