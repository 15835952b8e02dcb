"""models/rover.xml: compiles, survives random controls without MuJoCo warnings, has the intended
joint axes, and its mass, wheels, track, wheelbase and panel agree with the planner's parameters."""

from __future__ import annotations

import json
import math

import mujoco
import numpy as np
import pytest

from planner.errors import InputError
from planner.rover import DESIGN_FILE, RoverParams
from planner.scenarios import from_arrays
from sim.physics.episode import warning_counts
from sim.physics.scene import ROVER_XML, WHEELS, build_scene, load_rover_spec


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(ROVER_XML))


def _jid(m: mujoco.MjModel, name: str) -> int:
    return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)


def _random_controls_without_warnings(m: mujoco.MjModel, steps: int, seed: int = 0) -> mujoco.MjData:
    d = mujoco.MjData(m)
    rng = np.random.default_rng(seed)
    lo, hi = m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
    for i in range(steps):
        if i % 20 == 0:
            d.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(m, d)
    assert warning_counts(d) == {}
    assert np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()
    return d


def test_model_compiles_and_steps_with_random_controls(model: mujoco.MjModel) -> None:
    assert model.nu == 4
    assert (model.actuator_ctrllimited == 1).all()
    _random_controls_without_warnings(model, 400)


def test_generated_scene_steps_with_random_controls() -> None:
    rng = np.random.default_rng(1)
    elev = rng.random((8, 8)) * 0.3
    occ = np.zeros((8, 8), dtype=bool)
    occ[2, 5] = occ[6, 1] = True
    sc = from_arrays("t", occ, elev, slope_limit=False)
    scene = build_scene(sc, np.array([(1, 1), (1, 2), (2, 3)]))
    d = _random_controls_without_warnings(scene.model, 1500)
    assert d.qpos[2] > -1.0  # still on the terrain, not fallen through


def test_joint_axes(model: mujoco.MjModel) -> None:
    for w in WHEELS:
        j = _jid(model, f"wheel_{w}")
        assert model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
        np.testing.assert_allclose(model.jnt_axis[j], [0, 1, 0])
        s = _jid(model, f"susp_{w}")
        assert model.jnt_type[s] == mujoco.mjtJoint.mjJNT_SLIDE
        np.testing.assert_allclose(model.jnt_axis[s], [0, 0, 1])
        assert model.jnt_stiffness[s] > 0 and model.dof_damping[model.jnt_dofadr[s]] > 0


def test_geometry_matches_rover_params(model: mujoco.MjModel) -> None:
    p = RoverParams.default()
    root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "rover")
    assert model.body_subtreemass[root] == pytest.approx(p.mass_kg, rel=1e-9)
    centres = {}
    for w in WHEELS:
        g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"wheel_{w}")
        assert model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER
        assert model.geom_size[g][0] == pytest.approx(p.wheel_radius_m)
        assert model.geom_condim[g] == 6 and model.geom_priority[g] == 1
        # the cylinder's axis (its local z) lies along the axle (body y)
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, model.geom_quat[g])
        np.testing.assert_allclose(np.abs(mat.reshape(3, 3)[:, 2]), [0, 1, 0], atol=1e-9)
        b = model.geom_bodyid[g]
        centres[w] = model.body_pos[model.body_parentid[b]] + model.body_pos[b]
    assert centres["fl"][1] - centres["fr"][1] == pytest.approx(p.track_m)
    assert centres["rl"][1] - centres["rr"][1] == pytest.approx(p.track_m)
    assert centres["fl"][0] - centres["rl"][0] == pytest.approx(p.wheelbase_m)
    design = json.loads(DESIGN_FILE.read_text())
    g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "wheel_fl")
    assert model.geom_friction[g][2] == pytest.approx(design["crr"] * design["wheel_radius_m"])
    # panel: area and normal
    pg = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "panel")
    assert 4 * model.geom_size[pg][0] * model.geom_size[pg][1] == pytest.approx(p.panel_area_m2)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "panel")
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, model.site_quat[site])
    np.testing.assert_allclose(mat.reshape(3, 3)[:, 2], p.panel_normal_body, atol=1e-9)
    # independently of RoverParams' formula: the compiled panel, with the rover level and facing +x,
    # faces up and to the rear at the design file's tilt angle
    d = mujoco.MjData(model)
    mujoco.mj_forward(model, d)
    chassis_z = d.xmat[root].reshape(3, 3)[:, 2]
    normal = d.site_xmat[site].reshape(3, 3)[:, 2]
    tilt = math.degrees(math.acos(float(np.clip(normal @ chassis_z, -1, 1))))
    assert tilt == pytest.approx(design["panel_tilt_deg"], abs=1e-6)
    forward = d.xmat[root].reshape(3, 3)[:, 0]
    assert normal @ forward < 0 and abs(normal @ d.xmat[root].reshape(3, 3)[:, 1]) < 1e-9


def test_fits_corridor_and_turns_inside_a_cell(model: mujoco.MjModel) -> None:
    d = mujoco.MjData(model)
    mujoco.mj_forward(model, d)
    corners = []
    for g in range(model.ngeom):
        if model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0:
            continue
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
            hx, hy = model.geom_size[g][:2]
        elif model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER:
            hx, hy = model.geom_size[g][0], model.geom_size[g][1]
        else:
            continue
        c = d.geom_xpos[g][:2] - d.xpos[1][:2]
        corners += [c + [sx * hx, sy * hy] for sx in (-1, 1) for sy in (-1, 1)]
    corners = np.array(corners)
    width = corners[:, 1].max() - corners[:, 1].min()
    swept_radius = np.hypot(corners[:, 0], corners[:, 1]).max()
    assert width < 0.6  # a 1 m corridor with 0.2 m to spare on each side
    assert swept_radius < 0.45  # turning in place on a cell centre stays inside the 1 m cell


def test_bad_model_files_are_input_errors(tmp_path) -> None:  # noqa: ANN001
    with pytest.raises(InputError, match="does not exist"):
        load_rover_spec(tmp_path / "missing.xml")
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body></mujoco>")
    with pytest.raises(InputError, match="not a valid MuJoCo model"):
        load_rover_spec(bad)
    partial = tmp_path / "partial.xml"
    text = ROVER_XML.read_text()
    for line in ('<velocity name="wheel_rr" class="drive" joint="wheel_rr"/>',
                 '<actuatorfrc name="torque_rr" actuator="wheel_rr"/>'):
        assert line in text
        text = text.replace(line, "")
    partial.write_text(text)
    with pytest.raises(InputError, match="lacks actuator 'wheel_rr', sensor 'torque_rr'"):
        load_rover_spec(partial)
