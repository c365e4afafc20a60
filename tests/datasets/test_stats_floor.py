"""The std floor of the policy study's observation lever: constant entries stay bounded inputs."""

import json

import pytest

from lerobot_ff.contracts import REFERENCE_KEYS, WRENCH_KEYS
from lerobot_ff.datasets.stats_floor import REFERENCE_STD_FLOOR, WRENCH_STD_FLOOR, floor_std

NAMES = ["x.pos", *WRENCH_KEYS, *REFERENCE_KEYS]


def write_meta(root, std):
    (root / "meta").mkdir(parents=True)
    features = {"observation.state": {"dtype": "float32", "shape": [len(NAMES)], "names": NAMES}}
    (root / "meta" / "info.json").write_text(json.dumps({"features": features}))
    stats = {"observation.state": {"mean": [0.0] * len(NAMES), "std": std}, "action": {"std": [0.0]}}
    (root / "meta" / "stats.json").write_text(json.dumps(stats))


def test_constant_entries_get_their_floor_and_nothing_else_changes(tmp_path):
    std = [0.2, 0.0, 5.0, 0.0, 0.0, 0.5, 0.0, 0.1, 0.1, 0.05, 0.0, 0.0, 0.0]
    write_meta(tmp_path, std)
    changed = floor_std(tmp_path, "observation.state", {**WRENCH_STD_FLOOR, **REFERENCE_STD_FLOOR})
    assert changed == {
        "fx.N": (0.0, 2.0), "fz.N": (0.0, 2.0), "tx.Nm": (0.0, 0.2), "tz.Nm": (0.0, 0.2),
        "rx_d.pos": (0.0, 0.01), "ry_d.pos": (0.0, 0.01), "rz_d.pos": (0.0, 0.01),
    }  # fmt: skip
    stats = json.loads((tmp_path / "meta" / "stats.json").read_text())
    new = dict(zip(NAMES, stats["observation.state"]["std"], strict=True))
    assert new["x.pos"] == 0.2 and new["fy.N"] == 5.0 and new["ty.Nm"] == 0.5  # above the floor: kept
    assert new["x_d.pos"] == 0.1 and new["z_d.pos"] == 0.05
    assert min(new[key] / floor for key, floor in {**WRENCH_STD_FLOOR, **REFERENCE_STD_FLOOR}.items()) >= 1
    assert stats["action"] == {"std": [0.0]}  # other features untouched


def test_a_name_the_feature_lacks_or_a_short_std_is_refused_naming_the_file(tmp_path):
    write_meta(tmp_path, [1.0] * len(NAMES))
    with pytest.raises(ValueError, match=r"info.json: 'observation.state' has no entries \['cube.x'\]"):
        floor_std(tmp_path, "observation.state", {"cube.x": 1.0})
    with pytest.raises(ValueError, match="'action' is not a feature with named entries"):
        floor_std(tmp_path, "action", {"fx.N": 1.0})
    other = tmp_path / "short"
    write_meta(other, [1.0])
    with pytest.raises(ValueError, match=r"stats.json: 'observation.state' has no std per entry"):
        floor_std(other, "observation.state", WRENCH_STD_FLOOR)
