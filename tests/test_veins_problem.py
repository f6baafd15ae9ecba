"""The veins problem script at a small size: its tables, its self-checks, its figure."""

import numpy as np
import pytest

from problems import veins as V
from problems import wings_dir


def test_veins_script_small(tmp_path):
    if not (wings_dir() / V.TPS_NAME).is_file():
        pytest.skip(f"{V.TPS_NAME} not in {wings_dir()}")
    res = V.run(ids=("63001", "63050"), nulls=199, trials=60, synthetic=0)
    if res["skipped"]:
        pytest.skip(res["skipped"])
    assert len(res["wings"]) == 2
    for t in res["tests"].values():
        assert t.success and 0 < t.p_value <= 1 and t.n_junctions == 8
        assert set(t.per_landmark) == {1, 2, 3, 4}
    # the calibration of the real profiles with the junctions moved at random
    for (kind, _statistic), c in res["calibration"].items():
        assert kind == "real" and c.p_values.size == 60
    # every vein fit checks itself by its rebuild with the veins
    for row in res["models"]:
        assert row["status"] in ("SUCCESS", "REBUILD_MISS", "NOT_CONVERGED")
        assert row["success"] == (row["status"] == "SUCCESS")
        if row["success"]:
            assert row["rebuild_lsq_veins"] <= 0.02
        assert all(row[f"t_{n}"] >= 0 for n in ("L2", "L3", "L4", "L5"))
        assert row["P_lo_veins"] <= row["P_lo_alone"] and row["P_hi_veins"] >= row["P_hi_alone"]
    fw = res["forward"]
    assert fw["plain"].success and fw["pulled"].success and fw["junction_shift"] > 1e-3
    # L3 meets the margin near the wing tip (why the tip control exists)
    assert np.all(np.abs(res["l3_to_tip"]) < 0.1)
    paths = V.save(res, tmp_path) + [V.plot(res, tmp_path)]
    assert all(p.is_file() for p in paths)
    text = (tmp_path / "veins_junction_test.csv").read_text()
    assert "pooled" in text and "tip control" in text and "lsq veins" in text
