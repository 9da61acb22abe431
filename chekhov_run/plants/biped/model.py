"""The biped's MJCF model: loading it, naming its parts, and measuring its state."""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources

import mujoco
import numpy as np

from chekhov_run.exceptions import PlantError

FEET: tuple[str, str] = ("left", "right")
_PREFIX = {"left": "l", "right": "r"}
N_CORNERS = 4


def load_model() -> mujoco.MjModel:
    """Load the biped's MJCF shipped as package data (``chekhov_run/plants/biped/biped.xml``).

    Returns:
        The compiled model: 1 ms step, ``implicitfast``, pyramidal friction cones.
    """
    xml = resources.files("chekhov_run.plants.biped").joinpath("biped.xml").read_text()
    return mujoco.MjModel.from_xml_string(xml)


def heaviest_body(model: mujoco.MjModel, root: int) -> int:
    """Return the heaviest body of ``root``'s subtree (the first of equals): the trunk.

    What a robot's trunk is cannot be read off the tree: the floating base is the
    Booster T1's trunk (11.7 of 31.6 kg) and the home biped's (21.4 of 40.1 kg), but
    a robot whose legs hang from a light pelvis carries its torso above it on a waist
    (Unitree's G1; ``tests/robots/heron``: a 3 kg pelvis under a 6 kg chest). The
    heaviest body is the torso in all of them.
    """
    bodies = [b for b in range(model.nbody) if descends(model, b, root)]
    return max(bodies, key=lambda b: (float(model.body_mass[b]), -b))


def descends(model: mujoco.MjModel, body: int, ancestor: int) -> bool:
    """Whether ``body`` is ``ancestor`` or below it in the kinematic tree."""
    while body != ancestor and body != 0:
        body = int(model.body_parentid[body])
    return body == ancestor


def collision_geoms(model: mujoco.MjModel, body: int) -> list[int]:
    """Return the geoms that collide (contype or conaffinity set) welded to ``body``."""
    weld = model.body_weldid[body]
    return [
        g
        for g in range(model.ngeom)
        if model.body_weldid[model.geom_bodyid[g]] == weld
        and (model.geom_contype[g] or model.geom_conaffinity[g])
    ]


@dataclass(frozen=True)
class BipedIndex:
    """Indices of the model's parts the plant and the controller use.

    Attributes:
        root_body: id of the pelvis (its subtree is the whole robot).
        foot_body: body id per foot.
        corner_sites: site ids of the four sole corners per foot (contact points).
        sole_site: site id of the sole centre per foot (the swing-foot channel point).
        corner_geoms: geom ids of the four corner spheres per foot.
        floor_geom: geom id of the floor.
        actuated_dofs: dof index driven by each actuator, in actuator order, shape (nu,).
        tau_max: torque limit per actuator [N·m], shape (nu,).
        nominal_qpos: the standing keyframe, shape (nq,).
        mass: total mass [kg].
        trunk_body: id of the trunk, the robot's heaviest body (:func:`heaviest_body`):
            the pelvis of the home biped and the Booster T1's base ``Trunk``, but a body
            above the base when a light pelvis carries a heavy torso on a waist.
    """

    root_body: int
    foot_body: dict[str, int]
    corner_sites: dict[str, tuple[int, ...]]
    sole_site: dict[str, int]
    corner_geoms: dict[str, tuple[int, ...]]
    floor_geom: int
    actuated_dofs: np.ndarray
    tau_max: np.ndarray
    nominal_qpos: np.ndarray
    mass: float
    trunk_body: int

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> BipedIndex:
        """Look the parts up by name.

        Args:
            model: the biped model (see :func:`load_model`).

        Returns:
            The index.

        Raises:
            PlantError: when the model lacks a part the controller needs.
        """
        try:
            root = model.body("pelvis").id
            foot_body = {f: model.body(f"{_PREFIX[f]}_foot").id for f in FEET}
            corner_sites = {
                f: tuple(model.site(f"{_PREFIX[f]}_c{i}").id for i in range(N_CORNERS))
                for f in FEET
            }
            corner_geoms = {
                f: tuple(model.geom(f"{_PREFIX[f]}_c{i}").id for i in range(N_CORNERS))
                for f in FEET
            }
            sole_site = {f: model.site(f"{_PREFIX[f]}_sole").id for f in FEET}
            floor = model.geom("floor").id
            key = model.key("stand").id
        except KeyError as exc:
            raise PlantError(
                f"the biped model lacks a named part ({exc}); expected pelvis, l_/r_foot, "
                "l_/r_c0..c3 sites and geoms, l_/r_sole sites, floor and the 'stand' keyframe"
            ) from exc
        joints = model.actuator_trnid[:, 0]
        dofs = np.asarray(model.jnt_dofadr[joints], dtype=int)  # (nu,)
        tau_max = np.abs(model.actuator_ctrlrange[:, 1]).astype(float)  # (nu,)
        return cls(
            root_body=root,
            foot_body=foot_body,
            corner_sites=corner_sites,
            sole_site=sole_site,
            corner_geoms=corner_geoms,
            floor_geom=floor,
            actuated_dofs=dofs,
            tau_max=tau_max,
            nominal_qpos=np.array(model.key_qpos[key], dtype=float),
            mass=float(model.body_subtreemass[root]),
            trunk_body=root,
        )


@dataclass(frozen=True)
class Measurement:
    """The robot's state as the channels and the controller see it.

    Attributes:
        com: centre of mass [m], shape (3,).
        com_vel: centre-of-mass velocity [m/s], shape (3,).
        sole_pos: sole-centre position per foot [m], shape (3,).
        sole_vel: sole-centre linear velocity per foot [m/s], shape (3,).
        corners_down: number of corner spheres touching the floor per foot.
        other_contacts: number of the robot's contacts with the world's fixed geoms that
            are not a sole corner on the floor (a fall).
    """

    com: np.ndarray
    com_vel: np.ndarray
    sole_pos: dict[str, np.ndarray]
    sole_vel: dict[str, np.ndarray]
    corners_down: dict[str, int]
    other_contacts: int


class Sensor:
    """Measures the robot from MuJoCo data whose kinematics are up to date.

    Keeps its Jacobian buffers between calls so that a measurement allocates little.

    Attributes:
        pair_kind: what a contact between two geoms is, by ``(geom1, geom2)``, shape
            (ngeom, ngeom): 0 a left sole corner on the floor, 1 a right one, 2 another
            part of the robot on the floor or on any fixed geom of the world (a fall),
            3 a pair that is not the robot's on the world (a ball on the floor or on the
            robot).
    """

    def __init__(self, model: mujoco.MjModel, index: BipedIndex) -> None:
        self.model = model
        self.index = index
        self._jac = np.zeros((3, model.nv))  # (3, nv)
        robot = model.body_rootid[model.geom_bodyid] == model.body_rootid[index.root_body]
        world = model.geom_bodyid == 0
        touch = robot[:, None] & world[None, :]
        pair = np.where(touch | touch.T, 2, 3).astype(np.intp)
        for k, foot in enumerate(FEET):
            corners = list(index.corner_geoms[foot])
            pair[corners, index.floor_geom] = k
            pair[index.floor_geom, corners] = k
        self.pair_kind = pair
        self._pyramid_rows = np.arange(4)  # a condim-3 contact's pyramid edges in efc_force
        self._pyramidal = model.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL
        self._force6 = np.zeros(6)

    def contacts(self, data: mujoco.MjData) -> tuple[dict[str, int], int]:
        """Count corner-on-floor contacts per foot and the robot's other contacts.

        "Other" is a part of the robot but a sole corner on the floor, or on any other
        fixed geom of the world: what the plant takes for a fall. Contacts of bodies that
        are not the robot's (a ball on the floor, a ball on the kick plate) are no one's.

        Args:
            data: MuJoCo data after collision detection.

        Returns:
            (corners down per foot, number of other robot-on-world contacts).
        """
        ncon = int(data.ncon)
        if ncon == 0:
            return {"left": 0, "right": 0}, 0
        geom = data.contact.geom[:ncon]  # (ncon, 2)
        counts = np.bincount(self.pair_kind[geom[:, 0], geom[:, 1]], minlength=4).tolist()
        return {"left": counts[0], "right": counts[1]}, counts[2]

    def sole_normal_force(self, data: mujoco.MjData) -> float:
        """Total normal force of the floor on the sole corners [N] (the soles' force sensors).

        With pyramidal cones and ``condim`` 3 a contact's normal force is the sum of its
        four pyramid edge forces in ``efc_force``; otherwise (elliptic cones, other
        condims, excluded contacts) each contact goes through ``mj_contactForce``.

        Args:
            data: MuJoCo data after ``mj_step2`` (contacts and constraint forces agree).

        Returns:
            Σ f_z over the corner-on-floor contacts.
        """
        ncon = int(data.ncon)
        if ncon == 0:
            return 0.0
        con = data.contact
        feet = self.pair_kind[con.geom[:ncon, 0], con.geom[:ncon, 1]] < 2  # (ncon,)
        adr, dim = con.efc_address[:ncon][feet], con.dim[:ncon][feet]
        if self._pyramidal and adr.size and (adr >= 0).all() and (dim == 3).all():
            return float(data.efc_force[adr[:, None] + self._pyramid_rows].sum())
        total = 0.0
        for i in np.flatnonzero(feet).tolist():
            mujoco.mj_contactForce(self.model, data, i, self._force6)
            total += float(self._force6[0])  # contact frame: normal first
        return total

    def measure(
        self, data: mujoco.MjData, contacts: tuple[dict[str, int], int] | None = None
    ) -> Measurement:
        """Measure CM and sole states from data with current kinematics and ``cvel``.

        Args:
            data: MuJoCo data after ``mj_step1`` (or kinematics + ``mj_comVel``).
            contacts: the result of :meth:`contacts` when already computed.

        Returns:
            The measurement.
        """
        m, idx, jac = self.model, self.index, self._jac
        mujoco.mj_jacSubtreeCom(m, data, jac, idx.root_body)
        com_vel = jac @ data.qvel
        sole_pos: dict[str, np.ndarray] = {}
        sole_vel: dict[str, np.ndarray] = {}
        for foot in FEET:
            site = idx.sole_site[foot]
            mujoco.mj_jacSite(m, data, jac, None, site)
            sole_pos[foot] = data.site_xpos[site].copy()
            sole_vel[foot] = jac @ data.qvel
        down, other = self.contacts(data) if contacts is None else contacts
        return Measurement(
            com=data.subtree_com[idx.root_body].copy(),
            com_vel=com_vel,
            sole_pos=sole_pos,
            sole_vel=sole_vel,
            corners_down=down,
            other_contacts=other,
        )


def measured_cop(
    model: mujoco.MjModel, data: mujoco.MjData, floor_geom: int, robot_body: int
) -> np.ndarray:
    """Centre of pressure of the floor contacts, ``p = Σ fz_i p_i / Σ fz_i`` [m].

    On flat ground this is the ZMP. Uses the contact forces of the last step.

    Args:
        model: the model.
        data: data after a step.
        floor_geom: id of the floor geom.
        robot_body: a body of the robot (its pelvis): only the floor's contacts with the
            robot's tree count (a ball on the floor is not the robot's).

    Returns:
        The CoP (x, y) [m], shape (2,); NaN when nothing touches the floor.
    """
    wrench = np.zeros(6)
    total = 0.0
    moment = np.zeros(2)
    root = int(model.body_rootid[robot_body])
    for i in range(data.ncon):
        con = data.contact[i]
        if floor_geom not in (con.geom1, con.geom2):
            continue
        other = con.geom2 if con.geom1 == floor_geom else con.geom1
        if model.body_rootid[model.geom_bodyid[other]] != root:
            continue
        mujoco.mj_contactForce(model, data, i, wrench)
        # The contact frame's first row is the normal; on a flat floor it is ±z.
        fz = abs(wrench[0] * con.frame[2])
        if not (np.isfinite(fz) and np.all(np.isfinite(con.pos[:2]))):
            continue  # a contact of a diverging step (the plant reports the divergence)
        total += fz
        moment += fz * con.pos[:2]
    if total <= 1e-9:
        return np.full(2, np.nan)
    return moment / total
