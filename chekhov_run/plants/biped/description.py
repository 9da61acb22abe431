"""A biped described in YAML: its model file, base, feet, legs and stance (pydantic).

A description names what a plant cannot guess from the MJCF; everything else (sole
polygons, masses, leg lengths, CM height, torque limits) is derived from the model by
:mod:`chekhov_run.plants.biped.loading`. The shape of the file is checked here, against
nothing but itself; whether its names exist in the model is checked there. Every problem is
a :class:`~chekhov_run.exceptions.RobotDescriptionError` naming the key and its line.

``python -m chekhov_run.plants.biped.description OUT.json`` writes the JSON Schema
(``make schemas``: ``schemas/robot.schema.json``).
"""

from __future__ import annotations

import difflib
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from chekhov_run.exceptions import RobotDescriptionError
from chekhov_run.io.yaml_lines import Loc, LocatedYaml, YamlLinesError, format_loc, read_yaml

#: The joints of a leg, hip to ankle, by position (the description's ``legs`` lists).
LEG_JOINTS = ("hip", "hip", "hip", "knee", "ankle", "ankle")
#: Index of the knee and of the first ankle joint in a leg's list.
KNEE, ANKLE = 3, 4
#: Largest description file read [bytes]: a description is a few dozen lines.
MAX_BYTES = 64_000
#: JSON Schema dialect of the generated schema (what pydantic emits).
DIALECT = "https://json-schema.org/draft/2020-12/schema"

Name = Annotated[str, Field(min_length=1, description="a name in the MJCF model")]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class MenagerieModel(_Strict):
    """A MuJoCo Menagerie model, resolved by the ``mujoco-menagerie`` package.

    The package honours ``MENAGERIE_ROOT`` (a local checkout); without it, it downloads
    the model into its cache on first use.
    """

    menagerie: Name = Field(description="the Menagerie robot name, e.g. booster_t1")
    file: str | None = Field(
        None,
        description="the MJCF file inside the robot's folder, e.g. t1.xml; default: the "
        "robot's default model (the robot alone, without its scene)",
    )


class PathModel(_Strict):
    """An MJCF file on disk."""

    path: str = Field(min_length=1, description="the MJCF file, relative to the description")


class Feet(_Strict):
    """The foot bodies; each sole is the lowest face of its collision geoms."""

    left: Name
    right: Name


def _six(joints: list[str]) -> list[str]:
    if len(joints) != len(LEG_JOINTS):
        raise ValueError(
            f"a leg has {len(LEG_JOINTS)} joints, hip to ankle (three hip joints, the knee, "
            f"two ankle joints); got {len(joints)}"
        )
    if len(set(joints)) != len(joints):
        raise ValueError(f"a leg names a joint twice: {joints}")
    return joints


#: What the schema says of a leg's list (the validator says it with a better message).
_SIX: dict[str, Any] = {"minItems": len(LEG_JOINTS), "maxItems": len(LEG_JOINTS)}


class Legs(_Strict):
    """The six joints of each leg, hip to ankle: three hip joints, the knee, two ankle joints."""

    left: list[Name] = Field(json_schema_extra=_SIX)
    right: list[Name] = Field(json_schema_extra=_SIX)

    _check = field_validator("left", "right")(_six)


class RobotDescription(_Strict):
    """Chekhov robot description: a torque-controlled biped in an MJCF model.

    Its actuators are replaced at load time by torque motors limited by the joints'
    ``actuatorfrcrange`` (or the actuators' force range); the file stays as published.
    """

    model_config = ConfigDict(title="Chekhov robot description")

    name: Name = Field(description="the robot's name (``--robot NAME``)")
    model: MenagerieModel | PathModel = Field(
        description="where the MJCF is: {menagerie: NAME, file: FILE} or {path: FILE}"
    )
    base: Name = Field(description="the floating-base body (its free joint carries the robot)")
    feet: Feet
    legs: Legs
    stance: Name = Field(description="the keyframe the robot starts from, standing")
    timestep: float = Field(
        0.001, gt=0.0, le=0.01, description="physics step [s]; the model's own is replaced"
    )


@dataclass(frozen=True)
class DescriptionFile:
    """A validated description with its file and the line of every key.

    Attributes:
        description: the validated description.
        path: the description file.
    """

    description: RobotDescription
    path: Path
    _yaml: LocatedYaml = field(repr=False, compare=False)

    def error(self, loc: Loc, message: str) -> RobotDescriptionError:
        """Return the error for a problem at the key ``loc`` (e.g. ``("legs", "left", 4)``)."""
        return RobotDescriptionError(
            str(self.path), [(format_loc(loc), self._yaml.position(loc)[0], message)]
        )


def _keys(loc: Loc) -> list[str]:
    """The keys a mapping at ``loc`` may have (for "did you mean")."""
    models: dict[Loc, tuple[type[BaseModel], ...]] = {
        (): (RobotDescription,),
        ("model",): (MenagerieModel, PathModel),
        ("feet",): (Feet,),
        ("legs",): (Legs,),
    }
    return [k for m in models.get(loc, ()) for k in m.model_fields]


def _message(error: Any, loc: Loc) -> str:
    text = str(error["msg"])
    for prefix in ("Value error, ", "Assertion failed, "):
        text = text.removeprefix(prefix)
    if error["type"] == "extra_forbidden":
        keys = _keys(loc[:-1])
        close = difflib.get_close_matches(str(loc[-1]), keys, n=1)
        text = "unknown key" + (f" (did you mean {close[0]!r}?)" if close else "")
        text += f"; the keys here: {', '.join(keys)}" if keys else ""
    elif error["type"] == "missing":
        text = "missing key"
    return text


def parse_description(text: str, path: str | Path) -> DescriptionFile:
    """Validate a description given as YAML text.

    Args:
        text: the YAML source.
        path: the file it came from (messages, and model paths relative to it).

    Returns:
        The validated description.

    Raises:
        RobotDescriptionError: every problem, each with its key and line.
    """
    source = str(path)
    try:
        located = read_yaml(text)
    except YamlLinesError as exc:
        raise RobotDescriptionError(source, [("", exc.line, exc.message)]) from None
    if not isinstance(located.data, dict):
        raise RobotDescriptionError(
            source, [("", 1, "a robot description is a YAML mapping (name: ..., model: ...)")]
        )
    try:
        description = RobotDescription.model_validate(located.data)
    except ValidationError as exc:
        issues: dict[tuple[str, int], str] = {}
        for error in exc.errors():
            loc = tuple(error["loc"])
            # A union (model: menagerie | path) reports under each member's class name.
            loc = tuple(p for p in loc if p not in ("MenagerieModel", "PathModel"))
            key = (format_loc(loc), located.position(loc)[0])
            issues.setdefault(key, _message(error, loc))
        ordered = sorted(issues.items(), key=lambda item: item[0][1])
        raise RobotDescriptionError(source, [(k, line, m) for (k, line), m in ordered]) from None
    return DescriptionFile(description, Path(path), located)


def read_description(path: str | Path) -> DescriptionFile:
    """Read and validate a description file.

    Args:
        path: the YAML file.

    Returns:
        The validated description.

    Raises:
        RobotDescriptionError: the file cannot be read, is not UTF-8 YAML, or is invalid.
    """
    try:
        with open(path, "rb") as stream:
            raw = stream.read(MAX_BYTES + 1)
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise RobotDescriptionError(str(path), [("", None, f"cannot read it: {reason}")]) from None
    if len(raw) > MAX_BYTES:
        raise RobotDescriptionError(
            str(path), [("", None, f"larger than {MAX_BYTES} bytes: not a description")]
        )
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise RobotDescriptionError(
            str(path), [("", None, f"not UTF-8 text (byte {exc.start})")]
        ) from None
    return parse_description(text, path)


def render_schema() -> str:
    """Return the JSON Schema of a description, as committed in ``schemas/robot.schema.json``."""
    generated = RobotDescription.model_json_schema(by_alias=True, mode="validation")
    schema = {"$schema": DIALECT, "title": generated.pop("title"), **generated}
    return json.dumps(schema, indent=2, ensure_ascii=False, allow_nan=False) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Write the schema to the path given on the command line (``make schemas``).

    Args:
        argv: command-line arguments after the program name.

    Returns:
        The exit code.
    """
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m chekhov_run.plants.biped.description OUT.json", file=sys.stderr)
        return 2
    target = Path(args[0])
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(render_schema(), encoding="utf-8")
    print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
