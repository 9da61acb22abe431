"""A described biped loaded: its MJCF found, checked against the description, re-actuated.

:func:`load_robot` takes a robot's name (a description shipped in
``chekhov_run/plants/biped/robots/``) or a description file, and returns the
:class:`~chekhov_run.plants.biped.robot.Robot`:

1. the model file: ``{path: ...}`` relative to the description, or ``{menagerie: NAME,
   file: ...}`` through the ``mujoco-menagerie`` package (which honours
   ``MENAGERIE_ROOT``);
2. the names checked against the compiled model, each problem at its key and line;
3. through :class:`mujoco.MjSpec`: every actuator replaced by a torque motor on its joint
   (and on any leg joint without one), limited by the joint's ``actuatorfrcrange``, else
   the actuator's ``forcerange``, else a motor's own ``ctrlrange`` × gear; the keyframes'
   controls zeroed; the description's time step; a floor plane when the model has none
   (checkered, under a gradient sky: for pictures only);
   one site per sole vertex and one at each sole's centre (the controller's contact
   points). The file on disk is never written;
4. the soles, masses and lengths measured (:func:`~chekhov_run.plants.biped.robot.measure_robot`).

``python -m chekhov_run.plants.biped.loading NAME|FILE`` prints what was derived, or the
problems (exit 1).
"""

from __future__ import annotations

import difflib
import sys
from importlib import resources
from pathlib import Path

import mujoco
import numpy as np

from chekhov_run.exceptions import RobotDescriptionError
from chekhov_run.plants.biped.description import (
    DescriptionFile,
    MenagerieModel,
    read_description,
)
from chekhov_run.plants.biped.model import BipedIndex, collision_geoms, descends, heaviest_body
from chekhov_run.plants.biped.robot import (
    FEET,
    Robot,
    measure_robot,
    sole_polygon,
)

#: Name prefix of what the loader adds to a model (floor, sole sites): never a robot's own.
ADDED = "chekhov/"
FLOOR = f"{ADDED}floor"
#: How far a sole may be from the floor at the stance keyframe [m] (the home biped's, the
#: T1's and Heron's are within 1 mm: their keyframes stand on z = 0).
ON_FLOOR = 0.005


def sole_site(foot: str) -> str:
    """Name of the site the loader puts at a sole's centre (the swing-foot channel point)."""
    return f"{ADDED}{foot}_sole"


def corner_site(foot: str, i: int) -> str:
    """Name of the site the loader puts at a sole polygon's vertex ``i`` (a contact point)."""
    return f"{ADDED}{foot}_sole/{i}"


def shipped_descriptions() -> dict[str, Path]:
    """Return the descriptions shipped with the runtime, by robot name."""
    folder = Path(str(resources.files("chekhov_run.plants.biped").joinpath("robots")))
    return {p.stem: p for p in sorted(folder.glob("*.yaml"))}


def description_path(robot: str | Path) -> Path:
    """Return the description file of a robot name (shipped) or the path itself.

    Raises:
        RobotDescriptionError: a bare name that no shipped description has.
    """
    text = str(robot)
    shipped = shipped_descriptions()
    if isinstance(robot, str) and text in shipped:
        return shipped[text]
    path = Path(robot)
    if path.suffix in (".yaml", ".yml") or path.exists() or "/" in text:
        return path
    hint = difflib.get_close_matches(text, shipped, n=1)
    raise RobotDescriptionError(
        text,
        [
            (
                "",
                None,
                f"no robot named {text!r}"
                + (f" (did you mean {hint[0]!r}?)" if hint else "")
                + f"; shipped: {', '.join(shipped)}; or give a description file (.yaml)",
            )
        ],
    )


def model_path(doc: DescriptionFile) -> Path:
    """Return the MJCF file a description names.

    Raises:
        RobotDescriptionError: at ``model``: an unknown Menagerie robot, one not found
            under ``MENAGERIE_ROOT`` (or not downloadable), or a file that does not exist.
    """
    given = doc.description.model
    if not isinstance(given, MenagerieModel):
        path = (doc.path.parent / given.path).resolve()
        if not path.is_file():
            raise doc.error(("model", "path"), f"model file not found: {path}")
        return path
    import mujoco_menagerie  # only for Menagerie models: a download may follow

    try:
        entry = mujoco_menagerie.get(given.menagerie)
        folder = entry.path(progress=None)
    except mujoco_menagerie.MenagerieError as exc:
        raise doc.error(
            ("model", "menagerie"), f"{exc} (MENAGERIE_ROOT names a checkout)"
        ) from None
    if given.file is None:
        return folder / entry.entry(entry.default_model).file
    path = folder / given.file
    if not path.is_file():
        found = ", ".join(sorted(p.name for p in folder.glob("*.xml")))
        raise doc.error(("model", "file"), f"no {given.file} in {folder}; there: {found}")
    return path


def _names(model: mujoco.MjModel, kind: str, count: int) -> list[str]:
    return [getattr(model, kind)(i).name for i in range(count)]


def _unknown(what: str, name: str, known: list[str]) -> str:
    close = difflib.get_close_matches(name, known, n=1)
    return f"the model has no {what} {name!r}" + (f" (did you mean {close[0]!r}?)" if close else "")


def check_names(doc: DescriptionFile, model: mujoco.MjModel) -> None:
    """Check the description's names against the model, the first problem at its key.

    The base is a body with a free joint; each foot a body below the base with collision
    geoms; each leg six hinge joints, each below the one before, its foot below the last;
    the stance a keyframe.

    Raises:
        RobotDescriptionError: the first problem, naming the key and its line.
    """
    d = doc.description
    bodies = _names(model, "body", model.nbody)
    joints = _names(model, "joint", model.njnt)
    if d.base not in bodies:
        raise doc.error(("base",), _unknown("body", d.base, bodies))
    base = model.body(d.base).id
    first = model.body_jntadr[base]
    if model.body_jntnum[base] < 1 or model.jnt_type[first] != mujoco.mjtJoint.mjJNT_FREE:
        raise doc.error(("base",), f"{d.base!r} has no free joint: the base is the floating body")
    if model.jnt_dofadr[first] != 0:  # the whole-body QP's base rows are dofs 0–5
        raise doc.error(
            ("base",),
            f"{d.base!r}'s free joint is not the model's first joint (its dofs start at "
            f"{model.jnt_dofadr[first]}): the robot comes first in the file",
        )
    for foot in FEET:
        name = getattr(d.feet, foot)
        if name not in bodies:
            raise doc.error(("feet", foot), _unknown("body", name, bodies))
    if d.feet.left == d.feet.right:
        raise doc.error(("feet", "right"), "the two feet are the same body")
    for foot in FEET:
        leg = getattr(d.legs, foot)
        above = base
        for i, name in enumerate(leg):
            loc = ("legs", foot, i)
            if name not in joints:
                raise doc.error(loc, _unknown("joint", name, joints))
            joint = model.joint(name).id
            if model.jnt_type[joint] != mujoco.mjtJoint.mjJNT_HINGE:
                raise doc.error(loc, f"{name!r} is not a hinge joint")
            body = int(model.jnt_bodyid[joint])
            if not descends(model, body, above):
                where = "the base" if i == 0 else repr(leg[i - 1])
                raise doc.error(loc, f"{name!r} is not below {where} (a leg goes hip to ankle)")
            above = body
        name = getattr(d.feet, foot)
        if not descends(model, model.body(name).id, above):
            raise doc.error(
                ("feet", foot), f"{name!r} is not below its leg's last joint {leg[-1]!r}"
            )
    shared = set(d.legs.left) & set(d.legs.right)
    if shared:
        raise doc.error(("legs", "right"), f"both legs name {sorted(shared)}")
    keys = _names(model, "key", model.nkey)
    if d.stance not in keys:
        found = ", ".join(repr(k) for k in keys) or "none"
        raise doc.error(("stance",), _unknown("keyframe", d.stance, keys) + f"; keyframes: {found}")


def torque_limits(doc: DescriptionFile, model: mujoco.MjModel) -> dict[str, tuple[float, float]]:
    """Return each joint to drive and its torque range [N·m], in actuator order.

    The joints of the model's actuators first (each once), then every other joint that
    declares an ``actuatorfrcrange`` (in joint order: a leg's ankle, an arm whose file
    gives its torque limits only on the joints), then any leg joint still without one.
    A joint's range is its ``actuatorfrcrange``, else its actuator's ``forcerange`` ×
    gear (a transmission's force range is the actuator's, the joint feels
    ``τ = gear · f``), else, for a motor, ``ctrlrange × gear``.

    Raises:
        RobotDescriptionError: an actuator that does not drive a joint, or a joint with no
            torque limit anywhere.
    """
    limits: dict[str, tuple[float, float]] = {}
    for a in range(model.nu):
        joint_kinds = (int(mujoco.mjtTrn.mjTRN_JOINT), int(mujoco.mjtTrn.mjTRN_JOINTINPARENT))
        if int(model.actuator_trntype[a]) not in joint_kinds:
            raise doc.error(
                ("model",),
                f"actuator {model.actuator(a).name!r} does not drive a joint: not supported",
            )
        j = int(model.actuator_trnid[a, 0])
        name = model.joint(j).name
        if name in limits:
            continue
        if model.jnt_actfrclimited[j]:
            lo, hi = model.jnt_actfrcrange[j]
        elif model.actuator_forcelimited[a]:
            lo, hi = sorted(model.actuator_forcerange[a] * model.actuator_gear[a, 0])
        elif (
            model.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED
            and model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE
            and model.actuator_ctrllimited[a]
        ):
            lo, hi = sorted(model.actuator_ctrlrange[a] * model.actuator_gear[a, 0])
        else:
            raise doc.error(
                ("model",),
                f"joint {name!r} has no torque limit: give it an actuatorfrcrange or its "
                "actuator a forcerange",
            )
        limits[name] = (float(lo), float(hi))
    for j in range(model.njnt):
        name = model.joint(j).name
        if model.jnt_actfrclimited[j] and name not in limits:
            lo, hi = model.jnt_actfrcrange[j]
            limits[name] = (float(lo), float(hi))
    for foot in FEET:
        for i, name in enumerate(getattr(doc.description.legs, foot)):
            j = model.joint(name).id
            if name in limits:
                continue
            if not model.jnt_actfrclimited[j]:
                raise doc.error(
                    ("legs", foot, i),
                    f"{name!r} has no actuator and no actuatorfrcrange: its torque limit is "
                    "unknown",
                )
            lo, hi = model.jnt_actfrcrange[j]
            limits[name] = (float(lo), float(hi))
    for name, (lo, hi) in limits.items():
        if not (lo < 0.0 < hi):
            raise doc.error(("model",), f"joint {name!r}: torque range [{lo}, {hi}] excludes 0")
    return limits


def _rebuild(
    spec: mujoco.MjSpec, doc: DescriptionFile, limits: dict[str, tuple[float, float]]
) -> None:
    """Torque motors for the actuators, zero controls in the keyframes, the step, a floor."""
    for actuator in list(spec.actuators):
        spec.delete(actuator)
    for name, (lo, hi) in limits.items():
        motor = spec.add_actuator(name=f"{ADDED}{name}", target=name)
        motor.trntype = mujoco.mjtTrn.mjTRN_JOINT
        motor.set_to_motor()
        motor.gear[0] = 1.0
        motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        motor.ctrlrange = [lo, hi]
        motor.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE
    for key in spec.keys:
        key.ctrl = np.zeros(len(limits))
        key.act = np.zeros(0)
    spec.option.timestep = doc.description.timestep
    planes = [g for g in spec.worldbody.geoms if g.type == mujoco.mjtGeom.mjGEOM_PLANE]
    if not planes:
        floor = spec.worldbody.add_geom(name=FLOOR, type=mujoco.mjtGeom.mjGEOM_PLANE)
        _contact_as_mujoco_defaults(floor)
        floor.size = [0.0, 0.0, 0.05]
        floor.rgba = [0.8, 0.8, 0.8, 1.0]
        floor.material = _add_looks(spec)


#: A geom's contact attributes, which an added geom would take from the model's ``<default>``.
_CONTACT: tuple[str, ...] = ("contype", "conaffinity", "condim", "friction", "solref")
_CONTACT += ("solimp", "solmix", "margin", "gap", "priority")


def _contact_as_mujoco_defaults(geom: mujoco.MjsGeom) -> None:
    """Give an added geom MuJoCo's built-in contact attributes, not the model's defaults.

    ``add_geom`` applies the model's main ``<default>`` class: a robot whose geoms default
    to ``contype="2" conaffinity="1"`` (collide with the world, never with each other)
    would get a floor of the same bits, which meets none of them:
    ``(2 & 1) | (2 & 1) = 0``. The floor is the world's, not the robot's: it is a plane
    as a file without defaults writes it (contype = conaffinity = 1, condim 3, friction
    1, solref 0.02 1), which collides with every geom a robot meant to touch the ground.
    """
    plain = mujoco.MjSpec().worldbody.add_geom()
    for attribute in _CONTACT:
        setattr(geom, attribute, getattr(plain, attribute))


def _add_looks(spec: mujoco.MjSpec) -> str:
    """Pictures only: biped.xml's checkered floor and gradient sky for an added floor.

    Returns:
        The floor's material (a checker, so that a walk is seen to move in a video).
    """
    grid = spec.add_texture(name=f"{ADDED}grid", type=mujoco.mjtTexture.mjTEXTURE_2D)
    grid.builtin = mujoco.mjtBuiltin.mjBUILTIN_CHECKER
    grid.rgb1, grid.rgb2 = [0.85, 0.85, 0.85], [0.7, 0.7, 0.7]
    grid.width = grid.height = 256
    material = spec.add_material(name=f"{ADDED}grid", texrepeat=[8.0, 8.0], reflectance=0.0)
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = grid.name
    if not any(t.type == mujoco.mjtTexture.mjTEXTURE_SKYBOX for t in spec.textures):
        sky = spec.add_texture(name=f"{ADDED}sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX)
        sky.builtin = mujoco.mjtBuiltin.mjBUILTIN_GRADIENT
        sky.rgb1, sky.rgb2 = [0.65, 0.75, 0.9], [0.25, 0.3, 0.4]
        sky.width = sky.height = 256
    return material.name


def _actuated_spec(
    doc: DescriptionFile, path: Path
) -> tuple[mujoco.MjSpec, dict[str, tuple[float, float]]]:
    """The model file as an :class:`mujoco.MjSpec`, checked and re-actuated; its motors' ranges.

    Raises:
        RobotDescriptionError: MuJoCo cannot load the file, or a name or a torque limit
            the description needs is not in it (at its key and line).
    """
    try:
        spec = mujoco.MjSpec.from_file(str(path))
        published = spec.compile()
    except ValueError as exc:
        reason = " ".join(str(exc).split())  # one line
        raise doc.error(("model",), f"MuJoCo cannot load {path}: {reason}") from None
    check_names(doc, published)
    limits = torque_limits(doc, published)
    _rebuild(spec, doc, limits)
    return spec, limits


def _add_sole_sites(spec: mujoco.MjSpec, doc: DescriptionFile, sole: dict[str, np.ndarray]) -> None:
    """A site at each sole vertex and one at each sole's bounding-box centre (foot frame)."""
    for foot in FEET:
        body = spec.body(getattr(doc.description.feet, foot))
        for i, vertex in enumerate(sole[foot]):
            body.add_site(name=corner_site(foot, i), pos=vertex, size=[0.004, 0, 0], group=5)
        lo, hi = sole[foot][:, :2].min(axis=0), sole[foot][:, :2].max(axis=0)
        centre = [*((lo + hi) / 2), sole[foot][0, 2]]
        body.add_site(name=sole_site(foot), pos=centre, size=[0.005, 0, 0], group=5)


def _check_on_floor(
    doc: DescriptionFile, model: mujoco.MjModel, data: mujoco.MjData, sole: dict[str, np.ndarray]
) -> None:
    """Check that both soles stand on the floor at the stance keyframe (``data``, current).

    The plant starts from the keyframe as it is: soles above the floor drop the robot
    onto it, soles below it start it inside the floor's contact. Every measured height
    (z_c, ω, the hips') is above the soles, not the floor.

    Raises:
        RobotDescriptionError: at ``stance``, a sole's mean height more than
            :data:`ON_FLOOR` from the floor's.
    """
    floor = float(data.geom_xpos[floor_geom(model)][2])
    for foot in FEET:
        body = model.body(getattr(doc.description.feet, foot)).id
        world = data.xpos[body] + sole[foot] @ data.xmat[body].reshape(3, 3).T
        height = float(world[:, 2].mean()) - floor  # [m]
        if abs(height) > ON_FLOOR:
            where = "above" if height > 0 else "below"
            raise doc.error(
                ("stance",),
                f"at {doc.description.stance!r} the {foot} sole is {abs(height) * 1000:.1f} mm "
                f"{where} the floor (z = {floor:g} m): a stance keyframe stands on it "
                f"(within {ON_FLOOR * 1000:g} mm)",
            )


def load_robot(robot: str | Path) -> Robot:
    """Load a described biped (a shipped robot's name, or a description file).

    Args:
        robot: ``booster_t1`` or ``path/to/robot.yaml``.

    Returns:
        The robot, its model re-actuated and its quantities derived.

    Raises:
        RobotDescriptionError: every problem with the description, at its key and line.
    """
    doc = read_description(description_path(robot))
    path = model_path(doc)
    spec, limits = _actuated_spec(doc, path)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(doc.description.stance).id)
    mujoco.mj_forward(model, data)
    sole: dict[str, np.ndarray] = {}
    for foot in FEET:
        name = getattr(doc.description.feet, foot)
        try:
            sole[foot] = sole_polygon(model, data, model.body(name).id)
        except ValueError as exc:
            raise doc.error(("feet", foot), f"{name!r}: {exc}") from None
        if len(sole[foot]) < 3:
            raise doc.error(("feet", foot), f"{name!r}: its lowest points span no area (no sole)")
    _check_on_floor(doc, model, data, sole)
    _add_sole_sites(spec, doc, sole)
    model = spec.compile()
    torque = {name: min(-lo, hi) for name, (lo, hi) in limits.items()}
    return measure_robot(model, doc.description, doc.path, path, torque, sole)


def robot_spec(robot: Robot) -> mujoco.MjSpec:
    """Return a fresh :class:`mujoco.MjSpec` of a loaded robot's model, to compose a scene with.

    The loader's steps again on the same files (its motors, floor and sole sites): the
    spec compiles to ``robot.model`` (the same parts at the same ids), and anything added
    to it after the robot's own bodies (a ball) comes after them.
    """
    doc = read_description(robot.source)
    spec, _ = _actuated_spec(doc, robot.model_file)
    _add_sole_sites(spec, doc, robot.sole)
    return spec


def floor_geom(model: mujoco.MjModel) -> int:
    """Return the id of the floor: the world body's first plane (the loader adds one)."""
    planes = np.flatnonzero(
        (model.geom_bodyid == 0) & (model.geom_type == mujoco.mjtGeom.mjGEOM_PLANE)
    )
    return int(planes[0])


def biped_index(robot: Robot) -> BipedIndex:
    """Return the parts the whole-body controller and the sensor use, by id.

    The contact points are the sole polygons' vertex sites; the "corner geoms" (a contact
    of which with the floor is a foot's) the feet's collision geoms.
    """
    m, d = robot.model, robot.description
    feet = {f: m.body(getattr(d.feet, f)).id for f in FEET}
    joints = m.actuator_trnid[:, 0]
    corners = {
        f: tuple(m.site(corner_site(f, i)).id for i in range(len(robot.sole[f]))) for f in FEET
    }
    return BipedIndex(
        root_body=m.body(d.base).id,
        foot_body=feet,
        corner_sites=corners,
        sole_site={f: m.site(sole_site(f)).id for f in FEET},
        corner_geoms={f: tuple(collision_geoms(m, feet[f])) for f in FEET},
        floor_geom=floor_geom(m),
        actuated_dofs=np.asarray(m.jnt_dofadr[joints], dtype=int),
        tau_max=np.array([robot.torque_limit[m.joint(j).name] for j in joints]),
        nominal_qpos=np.array(m.key_qpos[m.key(d.stance).id], dtype=float),
        mass=robot.mass,
        trunk_body=heaviest_body(m, m.body(d.base).id),
    )


def summary(robot: Robot) -> str:
    """Return what was derived from a robot's model, one quantity a line, with units."""
    lines = [
        f"robot {robot.name}: {robot.model_file}",
        f"  mass {robot.mass:.3f} kg; CM height at stance {robot.cm_height:.4f} m; "
        f"omega {robot.omega:.3f} 1/s",
        f"  hip width {robot.hip_width:.4f} m; step width {robot.step_width:.4f} m; "
        f"max step length {robot.max_step_length:.3f} m",
    ]
    for foot in FEET:
        length, width = robot.sole_size(foot)
        leg = robot.legs[foot]
        lines.append(
            f"  {foot}: sole {length:.4f} x {width:.4f} m ({len(robot.sole[foot])} vertices); "
            f"thigh {leg.thigh:.4f} m, shank {leg.shank:.4f} m, ankle {leg.ankle_height:.4f} m, "
            f"leg {leg.length:.4f} m"
        )
    torques = ", ".join(f"{j} {t:g}" for j, t in robot.torque_limit.items())
    lines.append(f"  torque limits [N·m]: {torques}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Print a robot's derived quantities; its description's problems and exit 1.

    Args:
        argv: command-line arguments after the program name.

    Returns:
        The exit code.
    """
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m chekhov_run.plants.biped.loading NAME|FILE", file=sys.stderr)
        return 2
    try:
        robot = load_robot(args[0])
    except RobotDescriptionError as exc:
        print(exc, file=sys.stderr)
        return 1
    print(summary(robot))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
