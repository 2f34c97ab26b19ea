"""Search and prosecute over a contending MAC: the keys reach the mission's radio."""

from __future__ import annotations

import pytest

from desim.scenarios import ScenarioError, load
from desim.scenarios import execute as run
from tests.conftest import SCENARIOS

MISSION = SCENARIOS / "search-prosecute-10x10.toml"


def test_csma_mission_counts_its_frames_and_repeats_exactly(tmp_path):
    over = {"network.mac": "csma", "scenario.duration": 80.0}
    a = run(load(MISSION, over), tmp_path / "a")
    run(load(MISSION, over), tmp_path / "b")
    assert (tmp_path / "a" / "trace.parquet").read_bytes() == \
        (tmp_path / "b" / "trace.parquet").read_bytes()
    s, kinds = a.summary, a.to_pandas()["kind"].value_counts()
    assert s["mac_frames"] == kinds["transmit"] > 0
    assert s["mac_collisions"] == kinds.get("collision", 0)
    assert s["mac_backoffs"] == kinds["backoff"]
    # the measured hop delays, pooled over the mission's message types, are those the
    # trace gives (every recv minus its sender's send), to the bit
    from desim.analysis import channel, hop_delays

    d = hop_delays(a.to_pandas())["delay"]
    assert s["mac_hop_delay_max_s"] == d.max() > 8 * 47 / 1e6
    assert s["mac_hop_delay_mean_s"] == channel(a.to_pandas()).loc["all", "delay_mean"]


def test_the_thesis_radio_adds_no_mac_entries():
    s = run(load(MISSION, {"scenario.duration": 20.0})).summary
    assert not [k for k in s if k.startswith("mac_")] and "dropped_suppressed" not in s


@pytest.mark.parametrize(("over", "key"), [
    ({"network.shadowing_db": 4.0}, "network.shadowing_db"),
    ({"network.link": "log_distance", "network.mode": "global"}, "network.comm_range"),
    ({"network.bitrate": 2e6}, "network.bitrate"),
])
def test_mission_model_keys_are_checked(over, key):
    with pytest.raises(ScenarioError, match=key):
        load(MISSION, over)
