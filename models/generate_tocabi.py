"""Writes models/tocabi.urdf from ../shared/tocabi/tocabi_facts.json (deterministic).

Usage: `python -m models.generate_tocabi [--facts PATH] [--output PATH]`.

What is taken from the facts file and what is our own choice:
- kinematic tree (parents, children, origins, axes), link masses and CoMs: as published.
- link inertias: the 31 links flagged in `implausible_inertia_links` have the motor inertia
  folded into the moment about one axis (the joint axis; for Wrist2 the largest axis). We
  remove it from the link and put it back on the actuator as reflected rotor inertia
  (`<drake:rotor_inertia>` = removed / 100^2 with `<drake:gear_ratio value="100"/>`). The
  removed amount is the facts' `excess` plus a small extra (<= 0.8 % of the excess for the
  leg links, <= 1.2 % for the torso) chosen by bisection so that the principal moments
  satisfy the triangle inequality with a slack of `TRIANGLE_SLACK` of the two smaller
  moments; link moment + reflected inertia equals the published moment about that axis.
- effort limits: MuJoCo actuator ctrlrange; damping: MuJoCo joint class damping; Coulomb
  friction loss is not modelled. Position limits: `POSITION_LIMITS` below for the legs,
  MuJoCo ranges for the upper body.
- visual geometry: the facts' collision primitives (sole box at the MuJoCo width 0.13 m),
  plus an ankle-to-sole bracket box on each foot (ours); collision geometry: only the soles,
  small spheres whose lowest points are `SOLE_CONTACT_POINTS_IN_FOOT`.
"""

from __future__ import annotations

import argparse
import json
import pathlib

import numpy as np

from models import (
    ACTUATED_JOINT_NAMES,
    ANKLE_HEIGHT,
    CONTACT_SPHERE_RADIUS,
    GEAR_RATIO,
    LEFT_FOOT_BODY,
    LEFT_SOLE_FRAME,
    MODEL_NAME,
    RIGHT_FOOT_BODY,
    RIGHT_SOLE_FRAME,
    SOLE_CONTACT_POINTS_IN_FOOT,
    SOLE_HUNT_CROSSLEY_DISSIPATION,
    SOLE_MU_DYNAMIC,
    SOLE_MU_STATIC,
    SOLE_POINT_CONTACT_STIFFNESS,
    SOLE_RELAXATION_TIME,
    SOLE_THICKNESS,
    SOLE_WIDTH,
    TOCABI_URDF,
    actuator_name,
)

DEFAULT_FACTS = (
    pathlib.Path(__file__).resolve().parents[2] / "shared" / "tocabi" / "tocabi_facts.json"
)
TRIANGLE_SLACK = 0.01  # required slack I1 + I2 - I3 as a fraction of I1 + I2 [-]
_AXIS = {"x": 0, "y": 1, "z": 2}

# Leg joint position limits [rad] (the URDF's +-3.14 are placeholders). Wide enough for walking,
# stepping and crouching, tight enough to stop unphysical folding (knee never hyperextends).
POSITION_LIMITS: dict[str, tuple[float, float]] = {
    "HipYaw": (-1.0, 1.0),
    "HipRoll": (-0.8, 0.8),
    "HipPitch": (-2.0, 1.0),  # negative = thigh forward (flexion)
    "Knee": (0.0, 2.6),  # positive = flexion
    "AnklePitch": (-1.2, 1.0),
    "AnkleRoll": (-0.6, 0.6),
}

_COLOURS = {  # rgba per body group
    "torso": (0.92, 0.92, 0.94, 1.0),
    "leg": (0.25, 0.25, 0.28, 1.0),
    "foot": (0.85, 0.40, 0.10, 1.0),
    "arm": (0.70, 0.72, 0.76, 1.0),
    "head": (0.20, 0.30, 0.50, 1.0),
}


_CONTACT_PROPERTIES = (
    ("mu_static", SOLE_MU_STATIC),
    ("mu_dynamic", SOLE_MU_DYNAMIC),
    ("point_contact_stiffness", SOLE_POINT_CONTACT_STIFFNESS),
    ("hunt_crossley_dissipation", SOLE_HUNT_CROSSLEY_DISSIPATION),
    ("relaxation_time", SOLE_RELAXATION_TIME),
)


def _f(value: float) -> str:
    """Shortest text that round-trips the double exactly (deterministic); no '-0'."""
    value = float(value)
    if value == 0.0:
        return "0"
    return repr(int(value)) if value.is_integer() and abs(value) < 1e15 else repr(value)


def _vec(values) -> str:
    return " ".join(_f(v) for v in values)


def _colour_group(link: str) -> str:
    if link in (LEFT_FOOT_BODY, RIGHT_FOOT_BODY):
        return "foot"
    if any(k in link for k in ("Hip", "Thigh", "Knee", "Ankle")):
        return "leg"
    if any(k in link for k in ("Shoulder", "Armlink", "Elbow", "Forearm", "Wrist")):
        return "arm"
    if link in ("Neck_Link", "Head_Link"):
        return "head"
    return "torso"


def inertia_matrix(inertia: dict) -> np.ndarray:
    """3x3 matrix from URDF-style ixx..iyz entries [kg m^2]."""
    i = inertia
    return np.array(
        [
            [i["ixx"], i["ixy"], i["ixz"]],
            [i["ixy"], i["iyy"], i["iyz"]],
            [i["ixz"], i["iyz"], i["izz"]],
        ]
    )


def _triangle_slack(matrix: np.ndarray) -> float:
    m = np.sort(np.linalg.eigvalsh(matrix))
    return (m[0] + m[1] - m[2]) - TRIANGLE_SLACK * (m[0] + m[1])


def plausible_inertia(matrix: np.ndarray, axis: int, excess: float) -> tuple[np.ndarray, float]:
    """Removes the folded-in motor inertia about `axis`; returns (new matrix, removed amount).

    removed >= excess is the smallest amount (bisection, 1e-12 kg m^2) that leaves the
    triangle-inequality slack of TRIANGLE_SLACK.
    """

    def reduced(amount: float) -> np.ndarray:
        out = matrix.copy()
        out[axis, axis] -= amount
        return out

    lo, hi = excess, excess
    if _triangle_slack(reduced(lo)) < 0.0:
        others = np.trace(matrix) - matrix[axis, axis]
        hi = excess + 0.05 * others
        if _triangle_slack(reduced(hi)) < 0.0:
            raise ValueError(f"cannot make inertia plausible about axis {axis}")
        while hi - lo > 1e-12:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if _triangle_slack(reduced(mid)) < 0.0 else (lo, mid)
    return reduced(hi), hi


def _geometry_xml(prim: dict) -> str:
    if prim["type"] == "box":
        return f'<box size="{_vec(prim["size_full_xyz"])}"/>'
    if prim["type"] == "cylinder":
        return f'<cylinder radius="{_f(prim["radius"])}" length="{_f(prim["length"])}"/>'
    if prim["type"] == "sphere":
        return f'<sphere radius="{_f(prim["radius"])}"/>'
    raise ValueError(f"unknown primitive type {prim['type']!r}")


def _visual_primitives(link: dict) -> list[dict]:
    prims = [dict(p) for p in link["collision"]]
    if link["name"] in (LEFT_FOOT_BODY, RIGHT_FOOT_BODY):
        for p in prims:  # sole box: MuJoCo width, bottom exactly on the sole plane
            if p["type"] == "box":
                p["size_full_xyz"] = [p["size_full_xyz"][0], SOLE_WIDTH, SOLE_THICKNESS]
                p["origin_xyz"] = [p["origin_xyz"][0], 0.0, -ANKLE_HEIGHT + 0.5 * SOLE_THICKNESS]
        # Our addition (visual only): a bracket joining the ankle to the sole plate.
        top, bottom = -0.02, -ANKLE_HEIGHT + SOLE_THICKNESS
        prims.append(
            {
                "type": "box",
                "size_full_xyz": [0.05, 0.10, top - bottom],
                "origin_xyz": [0.0, 0.0, 0.5 * (top + bottom)],
                "origin_rpy": [0.0, 0.0, 0.0],
            }
        )
    return prims


def _link_xml(link: dict, matrix: np.ndarray) -> list[str]:
    name = link["name"]
    rgba = _vec(_COLOURS[_colour_group(name)])
    out = [f'  <link name="{name}">', "    <inertial>"]
    out.append(f'      <origin xyz="{_vec(link["com_xyz"])}" rpy="{_vec(link["com_rpy"])}"/>')
    out.append(f'      <mass value="{_f(link["mass"])}"/>')
    m = matrix
    out.append(
        f'      <inertia ixx="{_f(m[0, 0])}" ixy="{_f(m[0, 1])}" ixz="{_f(m[0, 2])}"'
        f' iyy="{_f(m[1, 1])}" iyz="{_f(m[1, 2])}" izz="{_f(m[2, 2])}"/>'
    )
    out.append("    </inertial>")
    for k, prim in enumerate(_visual_primitives(link)):
        out += [
            f'    <visual name="{name}_visual_{k}">',
            f'      <origin xyz="{_vec(prim["origin_xyz"])}" rpy="{_vec(prim["origin_rpy"])}"/>',
            f"      <geometry>{_geometry_xml(prim)}</geometry>",
            f'      <material name="{_colour_group(name)}"><color rgba="{rgba}"/></material>',
            "    </visual>",
        ]
    if name in (LEFT_FOOT_BODY, RIGHT_FOOT_BODY):
        r = CONTACT_SPHERE_RADIUS
        for k, p in enumerate(SOLE_CONTACT_POINTS_IN_FOOT):
            centre = (p[0], p[1], p[2] + r)
            out += [
                f'    <collision name="{name}_sole_{k}">',
                f'      <origin xyz="{_vec(centre)}" rpy="0 0 0"/>',
                f'      <geometry><sphere radius="{_f(r)}"/></geometry>',
                "      <drake:proximity_properties>",
                *[f'        <drake:{key} value="{_f(v)}"/>' for key, v in _CONTACT_PROPERTIES],
                "      </drake:proximity_properties>",
                "    </collision>",
            ]
    out.append("  </link>")
    return out


def _position_limits(joint: dict) -> tuple[float, float]:
    name = joint["name"]
    if name[:2] in ("L_", "R_"):
        key = name[2:].removesuffix("_Joint")
        if key in POSITION_LIMITS:
            return POSITION_LIMITS[key]
    lower, upper = joint["mjcf"]["range"]
    return float(lower), float(upper)


def _joint_xml(joint: dict) -> list[str]:
    out = [
        f'  <joint name="{joint["name"]}" type="{joint["type"]}">',
        f'    <parent link="{joint["parent"]}"/>',
        f'    <child link="{joint["child"]}"/>',
        f'    <origin xyz="{_vec(joint["origin_xyz"])}" rpy="{_vec(joint["origin_rpy"])}"/>',
    ]
    if joint["type"] == "revolute":
        lower, upper = _position_limits(joint)
        effort = max(abs(c) for c in joint["mjcf_actuator"]["ctrlrange"])
        velocity = joint["limit"]["velocity"]
        out += [
            f'    <axis xyz="{_vec(joint["axis"])}"/>',
            f'    <limit lower="{_f(lower)}" upper="{_f(upper)}" effort="{_f(effort)}"'
            f' velocity="{_f(velocity)}"/>',
            f'    <dynamics damping="{_f(joint["mjcf"]["damping"])}"/>',
        ]
    out.append("  </joint>")
    return out


def _transmission_xml(joint_name: str, rotor_inertia: float) -> list[str]:
    return [
        f'  <transmission name="{joint_name}_transmission">',
        "    <type>transmission_interface/SimpleTransmission</type>",
        f'    <joint name="{joint_name}"/>',
        f'    <actuator name="{actuator_name(joint_name)}">',
        f'      <drake:rotor_inertia value="{_f(rotor_inertia)}"/>',
        f'      <drake:gear_ratio value="{_f(GEAR_RATIO)}"/>',
        "    </actuator>",
        "  </transmission>",
    ]


def load_facts(path: pathlib.Path = DEFAULT_FACTS) -> dict:
    return json.loads(pathlib.Path(path).read_text())


def model_inertias(facts: dict) -> tuple[dict[str, np.ndarray], dict[str, float]]:
    """Plausible link inertias (about CoM, link frame) and reflected inertia per joint."""
    excess = {e["link"]: e for e in facts["implausible_inertia_links"]}
    parent_joint = {j["child"]: j["name"] for j in facts["joints"]}
    matrices, reflected = {}, {}
    for link in facts["links"]:
        m = inertia_matrix(link["inertia"])
        entry = excess.get(link["name"])
        if entry is not None:
            m, removed = plausible_inertia(m, _AXIS[entry["largest_diag_axis"]], entry["excess"])
            reflected[parent_joint[link["name"]]] = removed
        matrices[link["name"]] = m
    return matrices, reflected


def generate_urdf_text(facts: dict | None = None) -> str:
    """The complete URDF text; deterministic for given facts."""
    facts = load_facts() if facts is None else facts
    matrices, reflected = model_inertias(facts)
    revolute = [j["name"] for j in facts["joints"] if j["type"] == "revolute"]
    if tuple(revolute) != ACTUATED_JOINT_NAMES:
        raise ValueError("facts file joints differ from models.ACTUATED_JOINT_NAMES")
    lines = [
        '<?xml version="1.0"?>',
        "<!-- Generated by `python -m models.generate_tocabi` from tocabi_facts.json. -->",
        f'<robot name="{MODEL_NAME}" xmlns:drake="http://drake.mit.edu">',
    ]
    for link in facts["links"]:
        lines += _link_xml(link, matrices[link["name"]])
    for joint in facts["joints"]:
        lines += _joint_xml(joint)
    for name in ACTUATED_JOINT_NAMES:
        lines += _transmission_xml(name, reflected.get(name, 0.0) / GEAR_RATIO**2)
    for frame, body in ((LEFT_SOLE_FRAME, LEFT_FOOT_BODY), (RIGHT_SOLE_FRAME, RIGHT_FOOT_BODY)):
        xyz = _vec((0.0, 0.0, -ANKLE_HEIGHT))
        lines.append(f'  <frame name="{frame}" link="{body}" xyz="{xyz}" rpy="0 0 0"/>')
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--facts", type=pathlib.Path, default=DEFAULT_FACTS)
    parser.add_argument("--output", type=pathlib.Path, default=TOCABI_URDF)
    args = parser.parse_args(argv)
    args.output.write_text(generate_urdf_text(load_facts(args.facts)))
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
