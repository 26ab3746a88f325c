import numpy as np

from arm_reach.config import LayoutConfig, TargetSetConfig
from arm_reach.env.layout import target_set


def test_paper_layout_rings_and_angles():
    layout = LayoutConfig()
    train = target_set(layout.train, reach=0.2)
    test = target_set(layout.test, reach=0.2)
    assert train.shape == (72, 3) == (layout.train.size, 3)
    assert test.shape == (24, 3) == (layout.test.size, 3)
    r_train = np.round(np.linalg.norm(train, axis=1) / 0.2, 6)
    assert sorted(set(r_train)) == [0.35, 0.5, 0.65, 0.8]
    assert sorted(set(np.round(np.linalg.norm(test, axis=1) / 0.2, 6))) == [0.425, 0.575, 0.725]
    deg = lambda p: np.round(np.rad2deg(np.arctan2(p[:, 1], p[:, 0])) % 360, 6)  # noqa: E731
    assert sorted(set(deg(train))) == [20.0 * k for k in range(18)]
    assert sorted(set(deg(test))) == [10.0 + 45 * k for k in range(8)]
    assert np.all(train[:, 2] == 0) and np.all(test[:, 2] == 0)
    # no test target coincides with a training target
    d = np.linalg.norm(train[:, None] - test[None], axis=-1)
    assert d.min() > 0.01


def test_layout_follows_the_config_and_the_base():
    cfg = TargetSetConfig(radii=(0.5,), azimuths=4, azimuth_offset_deg=90, elevations_deg=(0, 30))
    pts = target_set(cfg, reach=2.0, base=np.array([1.0, 0.0, 0.5]))
    assert pts.shape == (8, 3)
    np.testing.assert_allclose(pts[0], [1.0, 1.0, 0.5], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(pts - [1.0, 0.0, 0.5], axis=1), 1.0)
    np.testing.assert_allclose(pts[4:, 2], 0.5 + np.sin(np.deg2rad(30)))
