"""Link models: which copies a receiver can decode, from distance alone.

Two models, chosen by name (``network.link``):

``unit_disk``
    The thesis' radio (Section 5.1.1): a link exists while the distance is at
    most ``comm_range``. It has no notion of power, so under a contending MAC
    an overlap is always a collision (no capture).

``log_distance``
    Log-distance path loss with log-normal shadowing (Rappaport, *Wireless
    Communications*, 2nd ed., Eqs. 4.68-4.69a):

    ``P_rx(d) = P_tx - PL(d0) - 10 n log10(d / d0) - X``,  ``d >= d0``

    (``PL(d0)`` for ``d < d0``), with ``X ~ N(0, sigma^2)`` in dB, truncated at
    ``+-3 sigma``. A copy is decoded when ``SNR = P_rx - N0 >= snr_threshold``
    (with overlapping transmissions, the SINR against the capture threshold:
    :mod:`desim.network.contention`).

    **Shadowing is per link and frozen for the run**: ``X`` of the link between
    UAVs ``u`` and ``v`` is a pure function of the pair and a salt drawn once
    from the network stream (a SplitMix64 hash of the link key mapped through
    the normal quantile), so both directions, every copy and every interferer
    on that link see the same ``X``, the same seed gives the same ``X`` and no
    draw depends on the order of events. Truncating at ``3 sigma`` bounds the
    farthest decodable distance, :attr:`LogDistance.reach`, so neighbour
    queries stay exact with a KD-tree of that radius.

    **The model's range** (:attr:`LogDistance.range`) is the distance at which
    the *median* SNR (``X = 0``) equals the threshold,
    ``d0 * 10 ** ((P_tx - PL(d0) - N0 - snr_threshold) / (10 n))``. The
    invariant sub-network rule (Section 5.2.2, ``stays_in_range``), the dynamic
    graph and the invariance monitor use it: a relay predicts staying within the
    median range of its sender. A link with favourable shadowing can carry
    copies beyond it; the prediction stays conservative on average.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from desim.network.links import within

#: Shadowing is truncated at this many standard deviations.
SHADOW_CLIP = 3.0

_M1, _M2 = np.uint64(0xBF58476D1CE4E5B9), np.uint64(0x94D049BB133111EB)
_GAMMA = np.uint64(0x9E3779B97F4A7C15)


def splitmix64(x: np.ndarray) -> np.ndarray:
    """SplitMix64 finaliser of uint64 values (Steele, Lea and Flood, OOPSLA 2014).

    Parameters
    ----------
    x : ndarray of uint64

    Returns
    -------
    ndarray of uint64
    """
    z = np.asarray(x, dtype=np.uint64) + _GAMMA
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


class UnitDisk:
    """The thesis' link: up while ``d <= comm_range`` (:func:`desim.network.links.within`).

    Parameters
    ----------
    comm_range : float, m
    """

    name = "unit_disk"
    has_power = False

    def __init__(self, comm_range: float) -> None:
        self.range = float(comm_range)
        #: Farthest distance any copy is decoded at, m.
        self.reach = self.range

    def decodable(self, d2: np.ndarray, keys: np.ndarray) -> np.ndarray:
        """Whether a copy over each link (squared distance ``d2``, m^2) is decoded."""
        return within(d2, self.range)


class LogDistance:
    """Log-distance path loss with frozen per-link log-normal shadowing (module notes).

    Parameters
    ----------
    tx_power_dbm : float, dBm
        Transmit power ``P_tx``.
    exponent : float
        Path-loss exponent ``n`` (2 in free space, 2.7-3.5 urban; Rappaport Table 4.2).
    ref_loss_db : float, dB
        Path loss ``PL(d0)`` at the reference distance (40.0 dB is free space at
        1 m and 2.4 GHz).
    ref_distance : float, m
        ``d0`` (> 0).
    noise_dbm : float, dBm
        Noise floor ``N0``.
    shadowing_db : float, dB
        Standard deviation ``sigma`` of the shadowing (0: none).
    snr_threshold_db : float, dB
        SNR a copy needs to be decoded.
    seed : numpy.random.Generator
        One 64-bit salt is drawn from it (only when ``shadowing_db > 0``).
    """

    name = "log_distance"
    has_power = True

    def __init__(self, *, tx_power_dbm: float, exponent: float, ref_loss_db: float,
                 ref_distance: float, noise_dbm: float, shadowing_db: float,
                 snr_threshold_db: float, seed: Any = None) -> None:
        if not exponent > 0:
            raise ValueError(f"path-loss exponent must be > 0, got {exponent}")
        if not ref_distance > 0:
            raise ValueError(f"reference distance must be > 0 m, got {ref_distance}")
        if not shadowing_db >= 0:
            raise ValueError(f"shadowing must be >= 0 dB, got {shadowing_db}")
        self.tx_power_dbm = float(tx_power_dbm)
        self.exponent = float(exponent)
        self.ref_loss_db = float(ref_loss_db)
        self.ref_distance = float(ref_distance)
        self.noise_dbm = float(noise_dbm)
        self.shadowing_db = float(shadowing_db)
        self.snr_threshold_db = float(snr_threshold_db)
        #: Link margin at ``d0`` with median shadowing, dB.
        self.margin_db = (self.tx_power_dbm - self.ref_loss_db - self.noise_dbm
                          - self.snr_threshold_db)
        if self.margin_db < 0:
            raise ValueError(
                f"no link at any distance: P_tx - PL(d0) - N0 - threshold = "
                f"{self.tx_power_dbm:g} - {self.ref_loss_db:g} - ({self.noise_dbm:g}) - "
                f"{self.snr_threshold_db:g} = {self.margin_db:g} dB")
        self.range = self.distance_at(self.margin_db)
        self.reach = self.distance_at(self.margin_db + SHADOW_CLIP * self.shadowing_db)
        if not math.isfinite(self.reach):
            raise ValueError(
                f"no finite range: d0 * 10^((margin + {SHADOW_CLIP:g} sigma) / (10 n)) = "
                f"{self.ref_distance:g} * 10^(({self.margin_db:g} + {SHADOW_CLIP:g} * "
                f"{self.shadowing_db:g}) / (10 * {self.exponent:g})) overflows")
        #: The strongest power a copy can arrive with (at ``d0``, shadowing at its clip), dBm.
        self.strongest_dbm = (self.tx_power_dbm - self.ref_loss_db
                              + SHADOW_CLIP * self.shadowing_db)
        self._salt = np.uint64(0)
        if self.shadowing_db > 0:
            from desim.network.faults import as_generator

            self._salt = np.uint64(as_generator(seed).integers(0, 2**63, dtype=np.int64))

    def distance_at(self, loss_beyond_d0_db: float) -> float:
        """Distance at which the path loss exceeds ``PL(d0)`` by ``loss_beyond_d0_db`` (m);
        ``inf`` past the largest float."""
        try:
            return self.ref_distance * 10.0 ** (loss_beyond_d0_db / (10.0 * self.exponent))
        except OverflowError:
            return math.inf

    def shadowing(self, keys: np.ndarray) -> np.ndarray:
        """Shadowing ``X`` (dB) of the links with :func:`~desim.network.links.link_key` ``keys``."""
        keys = np.asarray(keys, dtype=np.int64)
        if self.shadowing_db == 0:
            return np.zeros(keys.shape)
        from scipy.special import ndtr, ndtri

        u = (splitmix64(keys.astype(np.uint64) ^ self._salt) >> np.uint64(11)).astype(
            np.float64) * 2.0**-53
        lo = ndtr(-SHADOW_CLIP)
        z = ndtri(lo + (u + 0.5 * 2.0**-53) * (1.0 - 2.0 * lo))
        return self.shadowing_db * z

    def rx_dbm(self, d2: np.ndarray, keys: np.ndarray) -> np.ndarray:
        """Received power (dBm) over links of squared length ``d2`` (m^2) and keys ``keys``."""
        d = np.sqrt(np.maximum(np.asarray(d2, dtype=np.float64), self.ref_distance ** 2))
        loss = self.ref_loss_db + 10.0 * self.exponent * np.log10(d / self.ref_distance)
        return self.tx_power_dbm - loss - self.shadowing(keys)

    def snr_db(self, d2: np.ndarray, keys: np.ndarray) -> np.ndarray:
        """SNR (dB) of copies over the links."""
        return self.rx_dbm(d2, keys) - self.noise_dbm

    def decodable(self, d2: np.ndarray, keys: np.ndarray) -> np.ndarray:
        """Whether a copy with no interference is decoded: ``SNR >= snr_threshold_db``."""
        return self.snr_db(d2, keys) >= self.snr_threshold_db


#: Link models by ``network.link`` name.
LINK_MODELS = {"unit_disk": UnitDisk, "log_distance": LogDistance}


def dbm_to_mw(p_dbm: np.ndarray | float) -> np.ndarray:
    """Power in mW from dBm."""
    return np.power(10.0, np.asarray(p_dbm, dtype=np.float64) / 10.0)


def mw_to_db(p: np.ndarray | float) -> np.ndarray:
    """dB (dBm for mW) from a linear power ratio."""
    with np.errstate(divide="ignore"):
        return 10.0 * np.log10(np.asarray(p, dtype=np.float64))


__all__ = ["LINK_MODELS", "SHADOW_CLIP", "LogDistance", "UnitDisk", "dbm_to_mw", "mw_to_db",
           "splitmix64"]
