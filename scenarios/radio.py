"""The [network] keys of the link model and of channel access, and the radio they make.

``network.link`` picks the link model (:mod:`desim.network.pathloss`),
``network.mac`` the channel access (:mod:`desim.network.mac`); each model's
keys are accepted only with that model (a link-model key with
``link = "unit_disk"``, a MAC key with ``mac = "ideal"``, is an error naming the
key). With both defaults the radio is the thesis' and every run is what it was.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

from desim.errors import ScenarioError
from desim.network.links import unit_disk_pairs
from desim.network.mac import FLOOD_HEADER_BYTES, MAC_HEADER_BYTES, MACS, Aloha, Csma
from desim.network.pathloss import LINK_MODELS, LogDistance
from desim.scenarios.schema import SI_LIMITS, Checked, Field

#: Keys of ``network.link = "log_distance"`` and their defaults (file units).
LOG_DISTANCE = {
    "tx_power_dbm": Field("float", None, doc="transmit power, dBm (log_distance; 20)"),
    "path_loss_exponent": Field("float", None, positive=True,
                                doc="path-loss exponent n (log_distance; 3)"),
    "ref_loss_db": Field("float", None, doc="path loss at ref_distance, dB (log_distance; "
                                            "40, free space at 1 m and 2.4 GHz)"),
    "ref_distance": Field("length", None, positive=True,
                          doc="reference distance d0 (log_distance; 1 m)"),
    "noise_dbm": Field("float", None, doc="noise floor, dBm (log_distance; -95)"),
    "shadowing_db": Field("float", None, nonnegative=True, maximum=100.0,
                          doc="std. dev. of the per-link log-normal shadowing, dB "
                              "(log_distance; 0)"),
    "snr_threshold_db": Field("float", None,
                              doc="SNR a copy needs, dB (log_distance; 10)"),
}
LOG_DISTANCE_DEFAULTS = {"tx_power_dbm": 20.0, "path_loss_exponent": 3.0,
                         "ref_loss_db": 40.0, "ref_distance": 1.0, "noise_dbm": -95.0,
                         "shadowing_db": 0.0, "snr_threshold_db": 10.0}

#: Keys of a contending MAC; per key, the MACs that accept it.
MAC_KEYS = {
    "bitrate": (Field("float", None, positive=True,
                      doc="channel bit rate, bit/s (csma, aloha; 1e6)"), ("csma", "aloha")),
    "slot": (Field("time", None, positive=True,
                   doc="slot time, s (csma; slotted aloha: the slot, a frame's airtime; "
                       "20e-6)"),
             ("csma", "aloha")),
    "cw": (Field("int", None, positive=True,
                 doc="contention window, slots (csma; 32)"), ("csma",)),
    "cw_max": (Field("int", None, positive=True,
                     doc="largest window the doubling on a busy channel reaches, slots "
                         "(csma; cw: fixed)"), ("csma",)),
    "slotted": (Field("bool", None, doc="slotted ALOHA (aloha; false)"), ("aloha",)),
    "capture_db": (Field("float", None,
                         doc="SINR at which a copy survives an audible overlapping frame, "
                             "dB (csma, aloha with log_distance; 10)"), ("csma", "aloha")),
    "cs_threshold_dbm": (Field("float", None,
                               doc="carrier sense by energy, dBm: busy when the summed power "
                                   "of the frames on the air reaches it (csma with "
                                   "log_distance; default: busy when a sender is within the "
                                   "median range)"), ("csma",)),
}
MAC_DEFAULTS = {"bitrate": 1e6, "slot": 20e-6, "cw": 32, "slotted": False, "capture_db": 10.0}

#: The fixed keys [network] gains: the two model names.
FIELDS = {
    "link": Field("str", "unit_disk", choices=tuple(LINK_MODELS),
                  doc="link model: unit_disk (the thesis') or log_distance (path loss, "
                      "shadowing, SNR threshold)"),
    "mac": Field("str", "ideal", choices=MACS,
                 doc="channel access: ideal (fixed hop delay), csma or aloha (frames with "
                     "airtime, collisions)"),
    **LOG_DISTANCE,
    **{k: f for k, (f, _macs) in MAC_KEYS.items()},
    "relay": Field("str", "flood", choices=("flood", "probabilistic", "counter"),
                   doc="rebroadcast scheme (Ni et al. 1999): flood (every accepted copy with "
                       "hops left), probabilistic (with probability relay_p), counter "
                       "(cancelled once relay_counter copies were heard; needs csma or aloha)"),
    "relay_p": Field("float", None, positive=True, maximum=1.0,
                     doc="probabilistic: rebroadcast probability (0.5)"),
    "relay_counter": Field("int", None, positive=True,
                           doc="counter: copies heard that cancel a rebroadcast (3)"),
}
RELAY_DEFAULTS = {"relay_p": 0.5, "relay_counter": 3}


#: Largest magnitude of a level (dB, dBm): beyond any radio, and far from where a
#: power in mW (``10^(dBm / 10)``, shadowing at its clip added) or a sum of them
#: overflows. ``README``, "Reliability".
LEVEL_LIMIT_DB = 1000.0
#: The keys that are levels, dB or dBm.
LEVEL_KEYS = ("tx_power_dbm", "ref_loss_db", "noise_dbm", "snr_threshold_db", "capture_db",
              "cs_threshold_dbm")

#: The shortest slot, s: frame times are whole nanoseconds.
SLOT_MIN = 1e-9
#: Slots the smallest frame may last at most under CSMA, a hundred times what any
#: radio has (802.11 at 1 Mbit/s: 19 slots of 20 us). A node that found the channel
#: busy backs off a few slots and senses again, so a frame on the air costs each
#: waiting node about (its airtime / slot) / cw events: the mission of
#: ``search-prosecute-avoid.toml`` under CSMA ran 2.3 s with 20 us slots, 11 s with
#: 40 ns (9,400 slots), 58 s with 10 ns and minutes with 1 ns.
SLOTS_PER_FRAME_MAX = 1e4

#: The link budget's terms in dB and how each enters the margin at ``d0``,
#: ``P_tx - PL(d0) - N0 - threshold``.
_BUDGET_SIGNS = {"tx_power_dbm": 1.0, "ref_loss_db": -1.0, "noise_dbm": -1.0,
                 "snr_threshold_db": -1.0}


def budget_key(net: Mapping[str, Any]) -> str:
    """The key to name when a link budget falls short: of the budget's terms given,
    the one that lowers the margin the most below its default's (dB); when none
    does, ``tx_power_dbm`` if given, else ``snr_threshold_db``.

    >>> budget_key({"tx_power_dbm": 20.0, "ref_loss_db": None, "noise_dbm": None,
    ...             "snr_threshold_db": 500.0})
    'snr_threshold_db'
    """
    key, worst = None, 0.0
    for k, sign in _BUDGET_SIGNS.items():
        v = net.get(k)
        change = 0.0 if v is None else sign * (v - LOG_DISTANCE_DEFAULTS[k])
        if change < worst:
            key, worst = k, change
    if key is None:
        key = "tx_power_dbm" if net.get("tx_power_dbm") is not None else "snr_threshold_db"
    return key


#: The link model's keys, in the order :func:`range_key` tries them.
_RANGE_KEYS = ("tx_power_dbm", "noise_dbm", "ref_loss_db", "snr_threshold_db", "shadowing_db",
               "path_loss_exponent", "ref_distance")


def _margin_db(net: Mapping[str, Any]) -> float:
    """The link margin at ``d0`` of a [network] (SI values, defaults for keys not given), dB."""
    d = LOG_DISTANCE_DEFAULTS
    return (_value(net, "tx_power_dbm", d) - _value(net, "ref_loss_db", d)
            - _value(net, "noise_dbm", d) - _value(net, "snr_threshold_db", d))


def range_key(net: Mapping[str, Any]) -> str:
    """The key to name when a link budget's range overflows (a [network] of SI values):
    the first given key, in the order of :data:`_RANGE_KEYS`, whose default alone
    gives a finite range; else the first given.

    >>> range_key({"link": "log_distance", "tx_power_dbm": 1e9, "path_loss_exponent": 3.5})
    'tx_power_dbm'
    """
    given = [k for k in _RANGE_KEYS if net.get(k) is not None]
    for k in given:
        try:
            make_link({**net, k: None}, None)
        except ValueError:
            continue
        return k
    return given[0] if given else "tx_power_dbm"


def validate(c: Checked, src: str) -> None:
    """Refuse model keys the chosen models do not take, and link budgets with no link."""
    net = c.given["network"]
    link, mac = net["link"], net["mac"]
    if link == "unit_disk":
        for k in LOG_DISTANCE:
            if net[k] is not None:
                raise ScenarioError(src, f"network.{k}",
                                    'no link-model key with network.link = "unit_disk" '
                                    '(set link = "log_distance")', net[k])
    else:
        for k in LEVEL_KEYS:
            if net[k] is not None and abs(net[k]) > LEVEL_LIMIT_DB:
                raise ScenarioError(src, f"network.{k}", f"a level of magnitude at most "
                                    f"{LEVEL_LIMIT_DB:g} dB", net[k])
        if net["comm_range"] is not None:
            raise ScenarioError(src, "network.comm_range", "no comm_range with network.link = "
                                '"log_distance" (the range follows from the link budget)',
                                net["comm_range"])
        if net["mode"] != "limited":
            raise ScenarioError(src, "network.mode", '"limited" with network.link = '
                                '"log_distance"', net["mode"])
        try:
            make_link(c.si["network"], None)
        except ValueError as exc:
            if _margin_db(c.si["network"]) < 0:
                key, what = budget_key(net), "a link budget with a link at some distance"
            else:  # a margin so large, or an exponent so small, that no float holds the range
                key, what = range_key(c.si["network"]), "a link budget with a finite range"
            raise ScenarioError(src, f"network.{key}", f"{what} ({exc})", net[key]) from None
    for k, (_f, macs) in MAC_KEYS.items():
        if net[k] is not None and mac not in macs:
            raise ScenarioError(src, f"network.{k}",
                                f"no {k} with network.mac = \"{mac}\" (it is a key of "
                                + " or ".join(f'"{m}"' for m in macs) + ")", net[k])
    if net["capture_db"] is not None and link == "unit_disk":
        raise ScenarioError(src, "network.capture_db", 'no capture threshold with network.link'
                            ' = "unit_disk" (no power model: an overlap always collides)',
                            net["capture_db"])
    cs = net["cs_threshold_dbm"]
    if cs is not None and link == "unit_disk":
        raise ScenarioError(src, "network.cs_threshold_dbm", 'no carrier-sense threshold with '
                            'network.link = "unit_disk" (no power model: the carrier is sensed '
                            'within comm_range)', cs)
    if cs is not None:  # (a finite number: the field's check)
        strongest = make_link(c.si["network"], None).strongest_dbm
        if cs > strongest:
            warnings.warn(f"{src}: network.cs_threshold_dbm = {cs:g}: above the strongest "
                          f"power a frame arrives with ({strongest:g} dBm at ref_distance, "
                          f"shadowing at its clip): the carrier is never sensed busy",
                          stacklevel=2)
    relay = net["relay"]
    for k, scheme in (("relay_p", "probabilistic"), ("relay_counter", "counter")):
        if net[k] is not None and relay != scheme:
            raise ScenarioError(src, f"network.{k}", f'no {k} with network.relay = "{relay}" '
                                f'(it is a key of "{scheme}")', net[k])
    if relay == "counter" and mac == "ideal":
        raise ScenarioError(src, "network.relay", 'a scheme the ideal MAC can run (the '
                            'counter-based scheme needs network.mac = "csma" or "aloha")',
                            relay)
    if net["relay_counter"] is not None and net["relay_counter"] < 2:
        raise ScenarioError(src, "network.relay_counter", "an integer >= 2",
                            net["relay_counter"])
    if mac == "aloha" and net["slot"] is not None and not net["slotted"]:
        raise ScenarioError(src, "network.slot", "no slot with pure ALOHA (set slotted = true)",
                            net["slot"])
    if mac != "ideal":
        _check_airtime(c, src)
    if mac == "csma":
        try:
            make_access(c.si["network"])
        except ValueError as exc:
            raise ScenarioError(src, "network.cw_max", f"a window at least cw ({exc})",
                                net["cw_max"]) from None


def _check_airtime(c: Checked, src: str) -> None:
    """Refuse a bit rate at which even the smallest frame's airtime is beyond any time a
    run can hold, a slot below the nanosecond grid and, under CSMA, a slot that frame
    lasts more than :data:`SLOTS_PER_FRAME_MAX` of (naming the bit rate when the slot
    is the default); warn when the frame outlasts the run."""
    net = c.given["network"]
    bitrate = _value(c.si["network"], "bitrate", MAC_DEFAULTS)
    nbytes = MAC_HEADER_BYTES + FLOOD_HEADER_BYTES
    airtime = 8 * nbytes / bitrate  # s; finite: the bit rate is a positive finite number
    if airtime > SI_LIMITS["time"]:
        raise ScenarioError(src, "network.bitrate", f"a bit rate at which the smallest frame "
                            f"({nbytes} bytes) is on the air at most {SI_LIMITS['time']:g} s "
                            f"(it takes {airtime:.6g} s)", net["bitrate"])
    slot = _value(c.si["network"], "slot", MAC_DEFAULTS)
    if net["slot"] is not None and slot < SLOT_MIN:
        raise ScenarioError(src, "network.slot", f"a slot of at least {SLOT_MIN:g} s (frame "
                            "times are whole nanoseconds)", net["slot"])
    if net["mac"] == "csma" and airtime > SLOTS_PER_FRAME_MAX * slot:
        why = ("a node waiting for the channel senses it once a slot or so while a frame is "
               "on the air")
        if net["slot"] is None:
            raise ScenarioError(src, "network.bitrate", f"a bit rate at which the smallest "
                                f"frame ({nbytes} bytes) lasts at most {SLOTS_PER_FRAME_MAX:g} "
                                f"slots of {slot:g} s (at least "
                                f"{8 * nbytes / (SLOTS_PER_FRAME_MAX * slot):g} bit/s): {why}",
                                net["bitrate"])
        raise ScenarioError(src, "network.slot", f"a slot of at least "
                            f"{airtime / SLOTS_PER_FRAME_MAX:.6g} s, 1/{SLOTS_PER_FRAME_MAX:g} "
                            f"of the smallest frame's airtime ({airtime:.6g} s at "
                            f"{bitrate:g} bit/s): {why}", net["slot"])
    duration = c.si.get("scenario", {}).get("duration")
    if duration is not None and airtime > duration:
        warnings.warn(f"{src}: network.bitrate = {bitrate:g}: the smallest frame ({nbytes} "
                      f"bytes) is on the air {airtime:.6g} s, longer than the run "
                      f"({duration:g} s): no copy is received", stacklevel=3)


def warn_unreachable(c: Checked, src: str, positions: np.ndarray, moving: bool) -> None:
    """Refuse (static fleet) or warn (moving fleet) when no UAV can hear any other at t = 0.

    ``positions`` are the UAVs' start positions (m). The farthest distance a copy is
    ever decoded at is the link model's reach; when no pair of UAVs is within it (by
    the radio's own link test, :func:`~desim.network.links.unit_disk_pairs`), no
    copy is delivered at the start. SciPy's KD-tree is loaded only then, to name the
    nearest spacing.
    """
    net = c.si["network"]
    if c.given["network"]["link"] == "unit_disk" or len(positions) < 2:
        return
    reach = make_link(net, None).reach
    if len(unit_disk_pairs(positions, reach)):  # a pair linked by the radio's own test
        return
    from scipy.spatial import cKDTree  # only to name the nearest spacing

    nearest = float(cKDTree(positions).query(positions, k=2)[0][:, 1].min())
    if nearest <= reach:
        return
    given = c.given["network"]
    key = budget_key(given)
    what = (f"a link budget whose reach ({reach:.6g} m) covers the nearest spacing of the "
            f"UAVs ({nearest:.6g} m)")
    if not moving:
        raise ScenarioError(src, f"network.{key}", what + ": no copy can be delivered",
                            given[key])
    warnings.warn(f"{src}: network.{key}: no UAV can hear another at t = 0 (reach "
                  f"{reach:.6g} m, nearest spacing {nearest:.6g} m)", stacklevel=2)


def _value(net: Mapping[str, Any], key: str, defaults: Mapping[str, Any]) -> Any:
    v = net.get(key)
    return defaults[key] if v is None else v


def make_link(net: Mapping[str, Any], seed: Any) -> Any:
    """The link model of a checked [network] (SI values); ``None`` for the unit disk."""
    if net["link"] == "unit_disk":
        return None
    d = LOG_DISTANCE_DEFAULTS
    return LogDistance(
        tx_power_dbm=_value(net, "tx_power_dbm", d),
        exponent=_value(net, "path_loss_exponent", d),
        ref_loss_db=_value(net, "ref_loss_db", d),
        ref_distance=_value(net, "ref_distance", d),
        noise_dbm=_value(net, "noise_dbm", d),
        shadowing_db=_value(net, "shadowing_db", d),
        snr_threshold_db=_value(net, "snr_threshold_db", d),
        seed=seed,
    )


def make_access(net: Mapping[str, Any]) -> Csma | Aloha | None:
    """The access strategy of a checked [network]; ``None`` for the fixed hop delay."""
    d = MAC_DEFAULTS
    if net["mac"] == "csma":
        return Csma(cw=_value(net, "cw", d), cw_max=net.get("cw_max"),
                    slot=_value(net, "slot", d))
    if net["mac"] == "aloha":
        return Aloha(slotted=_value(net, "slotted", d), slot=_value(net, "slot", d))
    return None


def radio_options(net: Mapping[str, Any], world: Any) -> dict[str, Any]:
    """Keyword arguments of :class:`~desim.network.radio.Radio` for the models of [network].

    Empty for the thesis' radio (so nothing is drawn and no stream is made). The
    shadowing salt comes from the stream ``network.shadowing``, backoffs from
    ``network.mac``, the probabilistic relays' draws from ``network.relay``, all
    derived from the run seed.
    """
    out: dict[str, Any] = {}
    if net["link"] != "unit_disk":
        out["link"] = make_link(net, world.rng.get("network.shadowing"))
    if net.get("relay", "flood") == "probabilistic":
        out.update(relay_p=_value(net, "relay_p", RELAY_DEFAULTS),
                   relay_seed=world.rng.get("network.relay"))
    elif net.get("relay") == "counter":
        out["relay_counter"] = _value(net, "relay_counter", RELAY_DEFAULTS)
    access = make_access(net)
    if access is not None:
        out.update(access=access, bitrate=_value(net, "bitrate", MAC_DEFAULTS),
                   capture_db=_value(net, "capture_db", MAC_DEFAULTS),
                   mac_seed=world.rng.get("network.mac"))
        if net.get("cs_threshold_dbm") is not None:
            out["cs_threshold_dbm"] = net["cs_threshold_dbm"]
    return out


def mac_summary(radio: Any, net: Mapping[str, Any]) -> dict[str, Any]:
    """Summary entries of a contending MAC and of a relay scheme (none for the thesis')."""
    out: dict[str, Any] = {}
    if net.get("relay", "flood") != "flood":
        out["dropped_suppressed"] = int(radio.drops().get("suppressed", 0))
    st = radio.mac_stats()
    if not st:
        return out
    out.update({f"mac_{k}": v for k, v in st.items()})
    out["dropped_transmitting"] = int(radio.drops().get("transmitting", 0))
    return out


__all__ = [
    "FIELDS",
    "LOG_DISTANCE",
    "MAC_KEYS",
    "mac_summary",
    "make_access",
    "make_link",
    "radio_options",
    "validate",
    "warn_unreachable",
]
