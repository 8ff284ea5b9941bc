"""Forward kinematics of the shipped MJCF arms against independent DH implementations."""

import mujoco
import numpy as np
import pytest

from mp_gym.assets import asset_path

# Franka Emika Panda, modified (Craig) DH: rows (a_{i-1}, d_i, alpha_{i-1}).
PANDA_MDH = [
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -np.pi / 2),
    (0.0, 0.316, np.pi / 2),
    (0.0825, 0.0, np.pi / 2),
    (-0.0825, 0.384, -np.pi / 2),
    (0.0, 0.0, np.pi / 2),
    (0.088, 0.0, np.pi / 2),
]
PANDA_FLANGE_D = 0.107
PANDA_TCP_OFFSET = 0.1034  # Franka Hand: flange -> TCP along z, rotated -pi/4 about z
UR5E_SDH = [  # UR5e standard DH: rows (a_i, d_i, alpha_i)
    (0.0, 0.1625, np.pi / 2),
    (-0.425, 0.0, 0.0),
    (-0.3922, 0.0, 0.0),
    (0.0, 0.1333, np.pi / 2),
    (0.0, 0.0997, -np.pi / 2),
    (0.0, 0.0996, 0.0),
]


def _rot_x(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    T = np.eye(4)
    T[1:3, 1:3] = [[c, -s], [s, c]]
    return T


def _rot_z(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def _trans(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = x, y, z
    return T


def panda_fk(q: np.ndarray) -> np.ndarray:
    """TCP pose (4x4) of the Panda by the modified DH convention."""
    T = np.eye(4)
    for (a, d, alpha), theta in zip(PANDA_MDH, q, strict=True):
        T = T @ _rot_x(alpha) @ _trans(a, 0, 0) @ _rot_z(theta) @ _trans(0, 0, d)
    return T @ _trans(0, 0, PANDA_FLANGE_D) @ _rot_z(-np.pi / 4) @ _trans(0, 0, PANDA_TCP_OFFSET)


def ur5e_fk(q: np.ndarray) -> np.ndarray:
    """Flange pose (4x4) of the UR5e by the standard DH convention."""
    T = np.eye(4)
    for (a, d, alpha), theta in zip(UR5E_SDH, q, strict=True):
        T = T @ _rot_z(theta) @ _trans(0, 0, d) @ _trans(a, 0, 0) @ _rot_x(alpha)
    return T


CASES = {
    "panda": (("panda", "panda.xml"), "tcp", [f"joint{i}" for i in range(1, 8)], panda_fk),
    "ur5e_like": (
        ("ur5e_like", "ur5e_like.xml"),
        "flange",
        [f"ur_joint{i}" for i in range(1, 7)],
        ur5e_fk,
    ),
}


@pytest.mark.parametrize("robot", sorted(CASES))
@pytest.mark.parametrize("seed", range(5))
def test_forward_kinematics_matches_dh(robot: str, seed: int) -> None:
    path, site, joints, fk = CASES[robot]
    model = mujoco.MjModel.from_xml_path(str(asset_path(*path)))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    adr = [model.jnt_qposadr[model.joint(j).id] for j in joints]
    for _ in range(20):
        lo = model.jnt_range[[model.joint(j).id for j in joints], 0]
        hi = model.jnt_range[[model.joint(j).id for j in joints], 1]
        q = rng.uniform(lo, hi)
        data.qpos[adr] = q
        mujoco.mj_kinematics(model, data)
        T = fk(q)
        # Both sides are exact double-precision compositions of the same transforms;
        # 1e-9 leaves room for MuJoCo's float quaternion normalisation.
        np.testing.assert_allclose(data.site(site).xpos, T[:3, 3], atol=1e-9)
        np.testing.assert_allclose(data.site(site).xmat.reshape(3, 3), T[:3, :3], atol=1e-9)


def test_panda_model_facts(panda_model: mujoco.MjModel) -> None:
    m = panda_model
    arm = [m.joint(f"joint{i}").id for i in range(1, 8)]
    kp = [4500, 4500, 3500, 3500, 2000, 2000, 2000]
    np.testing.assert_array_equal(m.actuator_gainprm[:7, 0], kp)
    np.testing.assert_array_equal(-m.actuator_biasprm[:7, 2], m.actuator_gainprm[:7, 0] / 10)
    np.testing.assert_array_equal(m.actuator_forcerange[:7, 1], [87] * 4 + [12] * 3)
    assert np.all(m.body_gravcomp[m.jnt_bodyid[arm]] == 1.0)
    key = m.key("home")
    np.testing.assert_allclose(key.qpos[:7], [0, 0, 0, -np.pi / 2, 0, np.pi / 2, -np.pi / 4])
    data = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, data, key.id)
    mujoco.mj_forward(m, data)
    assert data.ncon == 0  # no self-contact at home
    mujoco.mj_step(m, data, nstep=500)
    # Gravity-compensated servos hold home (1 s): drift far below a millidegree.
    np.testing.assert_allclose(data.qpos[:7], key.qpos[:7], atol=1e-4)
