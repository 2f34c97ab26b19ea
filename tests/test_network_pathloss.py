"""Link models: log-distance path loss, frozen per-link shadowing, the model's range."""

from __future__ import annotations

import numpy as np
import pytest
import simpy

from desim.fleet import Fleet
from desim.network.links import link_key
from desim.network.messages import Request
from desim.network.pathloss import SHADOW_CLIP, LogDistance, UnitDisk
from desim.network.radio import Radio
from desim.trace import Trace


def _link(**kw):
    p = {"tx_power_dbm": 20.0, "exponent": 3.0, "ref_loss_db": 40.0, "ref_distance": 1.0,
         "noise_dbm": -95.0, "shadowing_db": 0.0, "snr_threshold_db": 10.0}
    p.update(kw)
    return LogDistance(**p)


def test_range_is_where_the_median_snr_meets_the_threshold():
    link = _link()
    assert link.range == pytest.approx(10 ** (65 / 30))
    snr = link.snr_db(np.array([link.range ** 2]), np.array([0]))
    assert snr[0] == pytest.approx(link.snr_threshold_db)
    assert link.reach == link.range  # no shadowing: nothing beyond it
    k = np.zeros(2, dtype=np.int64)
    assert link.decodable(np.array([(0.999 * link.range) ** 2, (1.001 * link.range) ** 2]),
                          k).tolist() == [True, False]


def test_reference_distance_and_loss_inside_it():
    link = _link(ref_distance=10.0, ref_loss_db=60.0)
    assert link.range == pytest.approx(10.0 * 10 ** (45 / 30))
    # inside d0 the loss is PL(d0)
    assert link.rx_dbm(np.array([1.0, 25.0]), np.zeros(2, dtype=np.int64)).tolist() == [
        pytest.approx(-40.0)] * 2


def test_no_link_at_any_distance_is_refused():
    with pytest.raises(ValueError, match="no link at any distance"):
        _link(tx_power_dbm=-60.0)


def test_a_range_past_the_largest_float_is_refused():
    """``d0 10^(margin / 10 n)`` overflows with a tiny exponent: refused, not a
    traceback from the power; the same margin over a normal exponent is a range."""
    with pytest.raises(ValueError, match="no finite range"):
        _link(exponent=0.01)
    with pytest.raises(ValueError, match="no finite range"):  # the reach, by the shadowing
        _link(exponent=0.1, tx_power_dbm=180.0, shadowing_db=50.0)
    assert _link(exponent=0.1, tx_power_dbm=180.0).range == pytest.approx(1e225)
    assert _link().distance_at(1e6) == np.inf


def test_shadowing_is_per_link_frozen_symmetric_and_truncated():
    link = _link(shadowing_db=6.0, seed=np.random.default_rng(3))
    keys = link_key(np.arange(1, 2001), np.arange(2001, 4001))
    x = link.shadowing(keys)
    assert np.array_equal(x, link.shadowing(keys))  # frozen
    assert link.shadowing(np.array([link_key(5, 9)]))[0] == link.shadowing(
        np.array([link_key(9, 5)]))[0]
    assert np.abs(x).max() <= SHADOW_CLIP * 6.0
    assert abs(x.mean()) < 4 * 6.0 / np.sqrt(len(x))
    assert x.std() == pytest.approx(6.0, rel=0.08)  # truncation at 3 sigma: 0.986 sigma
    assert link.reach == pytest.approx(link.range * 10 ** (18 / 30))
    other = _link(shadowing_db=6.0, seed=np.random.default_rng(4))
    assert not np.array_equal(x, other.shadowing(keys))


def test_unit_disk_model_is_the_predicate():
    u = UnitDisk(100.0)
    assert u.decodable(np.array([1e4, 1e4 + 1e-6]), np.zeros(2)).tolist() == [True, False]


def _chain(link, spacing, n=6, hop_delay=0.1):
    env, fleet = simpy.Environment(), Fleet()
    for i in range(n):
        fleet.spawn(0.0, id=i + 1, pos=[spacing * i, 0, 0])
    tr = Trace()
    radio = Radio(env, fleet, comm_range=1.0, hop_delay=hop_delay, hmax=n, link=link,
                  trace=tr)
    radio.broadcast(1, Request(origin=1, target=0, go_ahead=10.0))
    env.run()
    return radio, tr.to_arrow().to_pandas()


def test_ideal_mac_with_path_loss_reaches_by_snr():
    link = _link()  # range 146.8 m
    radio, df = _chain(link, 100.0)
    assert radio.comm_range == link.range
    rec = df[df.kind == "recv"]
    first = rec.groupby("uav").t.min()
    assert first.to_dict() == {1: pytest.approx(0.2), 2: pytest.approx(0.1),
                               3: pytest.approx(0.2), 4: pytest.approx(0.3),
                               5: pytest.approx(0.4), 6: pytest.approx(0.5)}
    # two hops (200 m) are beyond reach: nobody heard at that distance
    out = df[(df.kind == "drop") & df.data.str.contains("out_of_range")]
    assert out.empty


def test_shadowed_links_beyond_the_median_range_are_not_invariant():
    """A link decoded beyond the median range is one the invariance rule does not trust."""
    link = _link(shadowing_db=8.0, seed=np.random.default_rng(0))
    for spacing in np.linspace(1.05, 1.6, 12) * link.range:
        _radio, df = _chain(link, spacing, n=2)
        if (df.kind == "recv").any():
            assert df[df.kind == "drop"].data.tolist() == ['{"reason":"not_invariant"}']
            return
    pytest.fail("no shadowed link beyond the median range decoded (reach too short?)")
