"""The radio on the world's clock: hooked to the fleet tick, UAVs flying straight."""

import json

import numpy as np

from desim.agents.vehicles import Kinematic2D
from desim.network.messages import Request
from desim.network.radio import Radio
from desim.network.timing import on_grid
from desim.world import World


def world_with_radio(**kw):
    w = World(dt=0.1, seed=3, model=Kinematic2D())
    for i in range(6):
        w.spawn(id=i + 1, pos=[250.0 * i, 0.0, 0.0], heading=np.pi / 2, speed=15.0)
    radio = Radio(w.env, w.fleet, comm_range=300.0, hop_delay=0.1, hmax=3,
                  seed=w.rng.get("network"), trace=w.trace, **kw)
    w.add_hook(lambda _w, t: radio.on_tick(t))
    return w, radio


def test_flood_on_the_world_clock():
    w, radio = world_with_radio()
    got = []
    radio.subscribe(None, lambda d: got.append((d.uav, d.t)))

    def leader():
        yield w.env.timeout(1.05)
        radio.broadcast(1, Request(origin=1, target=1, go_ahead=w.now + 2.0))

    w.env.process(leader())
    w.run(until=5.0)
    assert got == [(2, on_grid(1.05 + 1 * 0.1)), (3, on_grid(1.05 + 2 * 0.1)),
                   (4, on_grid(1.05 + 3 * 0.1))]  # arrivals on the 1 ns grid
    assert radio.graph.n_ticks == 51
    assert radio.graph.n_changes == 5  # the chain's links, once: everyone flies in formation
    df = w.trace.to_pandas()
    assert "invariance_violation" not in df.kind.tolist()
    assert {json.loads(d)["reason"] for d in df[df.kind == "drop"].data} == {"duplicate", "ttl"}
