"""Second opinion on the generated URDF from the Python ecosystem: yourdfpy loads it, its tree
is valid, its inertials equal robot.toml, its stroke limits are robot.toml's, and in its zero
configuration (the assembled home pose) every <loop_joint> closes. (Pinocchio's reading of the
same file is in test_pinocchio.py.)

Inputs (paths.py): UPSPS_URDF (models/upsps.urdf), UPSPS_ROBOT (models/robot.toml).
yourdfpy is not optional: without it this module fails to import and the run fails.
"""

from __future__ import annotations

import tomllib
import xml.etree.ElementTree as ET

import numpy as np

try:
    import yourdfpy
except ImportError as e:  # a missing yourdfpy must fail the run, not skip the checks
    raise ImportError(
        f"the URDF check needs the `yourdfpy` package ({e}); install validation/requirements.txt "
        "(bash scripts/test-all.sh does) and run pytest with that environment's python"
    ) from e

from paths import ROBOT, URDF


def load():
    return yourdfpy.URDF.load(str(URDF), build_scene_graph=True, load_meshes=False)


def params():
    with open(ROBOT, "rb") as f:
        return tomllib.load(f)


def test_yourdfpy_loads_a_valid_tree_rooted_at_base():
    u = load()
    assert u.validate(), "yourdfpy rejects the URDF"
    links = {l.name for l in u.robot.links}
    children = [j.child for j in u.robot.joints]
    assert len(children) == len(set(children)), "a link has two parents"
    roots = links - set(children)
    assert roots == {"base"}, f"roots: {roots}"
    assert u.base_link == "base"
    for name in ["base", "central_cylinder", "central_piston", "platform"] + [
        f"leg{i}_{part}" for i in (1, 2, 3) for part in ("cylinder", "piston")
    ]:
        assert name in links, name
    # 4 prismatic actuators, 3 central S revolutes, 3 x 2 U-joint revolutes.
    types = [j.type for j in u.robot.joints if j.type != "fixed"]
    assert types.count("prismatic") == 4 and types.count("revolute") == 9, types


def test_masses_and_inertias_equal_robot_toml():
    p = params()
    u = load()
    link = {l.name: l for l in u.robot.links}

    def inertial(name):
        i = link[name].inertial
        assert i is not None, f"{name} has no inertial"
        return i.mass, i.origin[:3, 3], i.inertia

    m, com, inertia = inertial("platform")
    assert m == p["platform"]["mass"]
    np.testing.assert_array_equal(com, p["platform"]["com"])
    np.testing.assert_array_equal(inertia, np.array(p["platform"]["inertia"]))
    c = p["central"]
    m, com, inertia = inertial("central_piston")
    assert m == c["piston_mass"]
    np.testing.assert_array_equal(com, [0, 0, -c["piston_com_offset"]])
    np.testing.assert_array_equal(
        np.diag(inertia),
        [c["piston_inertia_transverse"], c["piston_inertia_transverse"], c["piston_inertia_axial"]],
    )
    assert inertial("central_cylinder")[0] == c["cylinder_mass"]
    for i in (1, 2, 3):
        for part, sign in (("cylinder", 1.0), ("piston", -1.0)):
            b = p[f"leg_{part}"]
            m, com, inertia = inertial(f"leg{i}_{part}")
            assert m == b["mass"]
            np.testing.assert_array_equal(com, [0, 0, sign * b["com_offset"]])
            np.testing.assert_array_equal(
                inertia, np.diag([b["inertia_transverse"], b["inertia_transverse"], b["inertia_axial"]])
            )
    # The intermediate links of the U and S joints are massless.
    for l in u.robot.links:
        if "_u_cross" in l.name or l.name.startswith("central_s_link"):
            assert l.inertial is None or l.inertial.mass == 0, l.name


def test_stroke_limits_are_robot_toml_strokes():
    p = params()
    u = load()
    joint = {j.name: j for j in u.robot.joints}
    strokes = [("central_prismatic", p["central"]["stroke"])] + [
        (f"leg{i + 1}_prismatic", leg["stroke"]) for i, leg in enumerate(p["legs"])
    ]
    for name, (lo, hi) in strokes:
        j = joint[name]
        offset = float(j.origin[:3, 3] @ (j.origin[:3, :3] @ j.axis))
        assert abs(offset + j.limit.lower - lo) < 1e-15, name
        assert abs(offset + j.limit.upper - hi) < 1e-15, name


def test_zero_configuration_closes_every_loop_joint():
    u = load()
    u.update_cfg(np.zeros(len(u.actuated_joint_names)))
    loops = ET.parse(URDF).getroot().findall("loop_joint")
    assert len(loops) == 3
    for lj in loops:
        assert lj.get("type") == "spherical"
        points = []
        for tag in ("link1", "link2"):
            e = lj.find(tag)
            xyz = np.array([float(v) for v in e.get("xyz", "0 0 0").split()])
            t = u.get_transform(frame_to=e.get("link"), frame_from=u.base_link)
            points.append(t[:3, :3] @ xyz + t[:3, 3])
        gap = np.linalg.norm(points[0] - points[1])
        assert gap < 1e-12, f"{lj.get('name')}: the loop is open by {gap:.3e} m at the zero configuration"
        # The platform point is A_i of robot.toml.
    p = params()
    for lj, leg in zip(loops, p["legs"]):
        xyz = [float(v) for v in lj.find("link2").get("xyz").split()]
        assert xyz == leg["platform"], lj.get("name")
