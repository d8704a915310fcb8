"""Top level: a ring of 1D ToF sensors seen through a Mitsuba scene, one RangeFrame per pose.

``ToFSimulator(scene, ring, preset)`` holds the compiled state for a trajectory (sub-ray pattern
on the device, frozen Dr.Jit frame function, per-unit calibration errors); call it with each pose,
with :meth:`ToFSimulator.simulate_batch` for several poses in one wavefront (same frames, fewer
kernel launches), or with :meth:`ToFSimulator.simulate_many` for a whole trajectory (same frames;
the trace of the next wavefront overlaps the read-out of the current one).
:func:`simulate_frame` is the one-shot pure function.

Seeds: ``seed`` (int or ``np.random.SeedSequence``) fixes the frame's Monte Carlo bounce directions
(a Dr.Jit TEA hash keyed by a 32-bit word drawn from it) and its Poisson counting noise (a numpy
PCG64 Generator whose 256-bit state is drawn from it at the same time). A frame does not depend on
the batch it is computed in. The per-unit bias depends only on the sensor serials, never on the
frame seed, as a real unit's calibration error does not change from frame to frame.
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError, require
from ..frames import HIT_KINDS, RangeFrame
from ..ringhead import RingHead
from .beam import beam_geometry, flat_target_path_factor
from .firmware import ambient_estimate, exact_readout, unit_errors, waveform_readout
from .presets import ToFPreset, load_preset
from .waveform import (
    ambient_per_bin,
    detections_per_pulse,
    draw_counts,
    photons_emitted,
)


def _seed_sequence(seed) -> np.random.SeedSequence:
    if isinstance(seed, np.random.SeedSequence):
        return seed
    if isinstance(seed, (int, np.integer)) and seed >= 0:
        return np.random.SeedSequence(int(seed))
    raise ConfigError(
        "tof.simulate", "seed", seed, "an int >= 0 or a numpy SeedSequence"
    )


def _seed_meta(ss: np.random.SeedSequence):
    return {"entropy": ss.entropy, "spawn_key": list(ss.spawn_key)}


class ToFSimulator:
    """A ring of ToF sensors in one scene, compiled once, called per pose.

    Parameters
    ----------
    scene : mitsuba.Scene
        Loaded once per trajectory; only the pose changes between calls.
    ring : RingHead
    preset : ToFPreset or str or path
    serials : sequence, optional
        One serial per active beam (seeds the per-unit bias); default ``"<preset>-<slot id>"``.
    truth_fn : callable, optional
        ``truth_fn(origins_world (n, 3), dirs_world (n, 3)) -> dict(true_range_m, hit_kind,
        incidence_deg)`` (e.g. from :mod:`pipescan.raycast`); default: the central ray through
        ``scene``, hit_kind ``wall`` on a hit and ``nothing`` on a miss.
    freeze : bool
        Use ``dr.freeze`` for the frame function.
    """

    def __init__(
        self,
        scene,
        ring: RingHead,
        preset,
        serials=None,
        truth_fn=None,
        freeze: bool = True,
    ):
        from .returns import ReturnTracer

        self.preset = preset if isinstance(preset, ToFPreset) else load_preset(preset)
        self.ring = ring
        self.truth_fn = truth_fn
        self.geom = beam_geometry(ring, self.preset.beam)
        if serials is None:
            serials = [f"{self.preset.name}-{int(i)}" for i in ring.ids]
        require(
            len(serials) == ring.n,
            "tof.simulate",
            "serials",
            f"{len(serials)} serials",
            f"one serial per active beam ({ring.n})",
        )
        self.serials = list(serials)
        self.offset, self.scale = unit_errors(self.preset, self.serials)
        self._preset_dict = self.preset.as_dict()
        self._beam_id = np.asarray(ring.ids, dtype=np.int64)
        self._phi_deg = np.degrees(ring.phi)
        self.tracer = ReturnTracer(scene, self.geom, self.preset, freeze=freeze)
        self._noise_bits = np.random.PCG64(0)  # re-seeded per frame (see _noise_rng)
        self._noise_gen = np.random.Generator(self._noise_bits)
        if not self.preset.exact:
            self.signal_per_fraction = (
                photons_emitted(self.preset) * self.preset.optics.pde
            )
            self.ambient_mean = ambient_per_bin(self.preset)
            fw = self.preset.firmware
            self.path_factor = (
                flat_target_path_factor(self.preset.beam)
                if fw.flat_target_calibration
                else 1.0
            )

    def __call__(self, pose: np.ndarray, seed) -> RangeFrame:
        """Simulate one frame at ``pose`` (4x4 ``T_world_from_robot``) with ``seed``."""
        return self.simulate_batch([pose], [seed])[0]

    def _check(self, poses, seeds):
        T = np.asarray(poses, dtype=np.float64)
        require(
            T.ndim == 3 and T.shape[1:] == (4, 4) and np.all(np.isfinite(T)),
            "tof.simulate",
            "pose",
            T.shape,
            "finite 4x4 T_world_from_robot matrices",
        )
        require(
            len(seeds) == len(T),
            "tof.simulate",
            "seeds",
            len(seeds),
            f"one seed per pose ({len(T)})",
        )
        sss = [_seed_sequence(s) for s in seeds]
        # One draw from each frame's SeedSequence: a 32-bit key for the Dr.Jit bounce directions
        # and a 256-bit PCG64 state for the counting noise (no child sequences: building them
        # cost more than the rest of the read-out).
        words = [ss.generate_state(5, np.uint64) for ss in sss]
        mc = [int(w[0] & 0xFFFFFFFF) for w in words]
        return T, (sss, words), mc

    def simulate_batch(self, poses, seeds) -> list[RangeFrame]:
        """Simulate several frames in one wavefront; frame ``k`` equals ``self(poses[k], seeds[k])``.

        Batching amortises the per-kernel launch cost over the frames of a trajectory.

        Parameters
        ----------
        poses : (K, 4, 4) float
        seeds : sequence of K ints or SeedSequences
        """
        T, seeds, mc = self._check(poses, seeds)
        raw = self.tracer.read(self.tracer.launch(T, mc))
        truth = self._truth_batch(T, raw)
        return self._readout(T, seeds, self.tracer.finish(raw), truth)

    def simulate_many(self, poses, seeds, batch: int = 64):
        """Frames for a whole trajectory, yielded in order; the same frames as :meth:`simulate_batch`.

        The poses go in wavefronts of ``batch`` frames. Dr.Jit launches kernels asynchronously, so
        once wavefront ``k`` has been read back (and its truth cast), wavefront ``k + 1`` is
        launched and runs on Dr.Jit's thread pool while this thread does the histograms, counting
        noise and firmware of wavefront ``k``: the two overlap on a multi-core CPU.

        Everything runs in the caller's thread, by design. An earlier version traced in a worker
        thread and crashed about one run in six (heap corruption, mixed-up frames): ``dr.freeze``
        traverses every object in Mitsuba's registry, not only this scene, on entry and writes
        their variables back on exit, so a Mitsuba object made or freed by another thread during
        the call (a truth ray caster, a renderer, the garbage collector) corrupts the call. With
        one thread nothing else can touch Dr.Jit while a frozen call is in progress. Code that
        consumes the frames between yields may use Dr.Jit freely; a host read there just waits
        for the wavefront in flight.
        """
        require(
            isinstance(batch, (int, np.integer)) and not isinstance(batch, bool) and batch >= 1,
            "tof.simulate",
            "batch",
            batch,
            "an int >= 1",
        )
        T, (sss, words), mc = self._check(poses, seeds)
        b = int(batch)
        starts = list(range(0, len(T), b))
        tracer = self.tracer
        launched = tracer.launch(T[:b], mc[:b]) if starts else None
        for i, a in enumerate(starts):
            sl = slice(a, a + b)
            raw = tracer.read(launched)
            truth = self._truth_batch(T[sl], raw)  # may itself use Dr.Jit: before the next launch
            if i + 1 < len(starts):
                nxt = slice(starts[i + 1], starts[i + 1] + b)
                launched = tracer.launch(T[nxt], mc[nxt])
            yield from self._readout(
                T[sl], (sss[sl], words[sl]), tracer.finish(raw), truth
            )

    def _noise_rng(self, w) -> np.random.Generator:
        """The frame's counting-noise generator: PCG64 at the state drawn by :meth:`_check`."""
        w = [int(x) for x in w]
        self._noise_bits.state = {
            "bit_generator": "PCG64",
            "state": {"state": (w[1] << 64) | w[2], "inc": (w[3] << 64) | w[4] | 1},
            "has_uint32": 0,
            "uinteger": 0,
        }
        return self._noise_gen

    def _readout(self, T, seeds, traced, truth) -> list[RangeFrame]:
        """Noise, firmware and the range tables of traced frames (numpy only)."""
        sss, words = seeds
        p = self.preset
        n = self.ring.n
        K = len(T)
        if p.exact:
            out = exact_readout(
                traced["centre_t"].ravel(),
                p,
                np.tile(self.offset, K),
                np.tile(self.scale, K),
            )
            hists = np.zeros((K, n, 0))
            per_pulse = np.zeros(K)
        else:
            sig = traced["hist"] * self.signal_per_fraction
            per_pulse = detections_per_pulse(
                sig.sum(axis=2) + self.ambient_mean * p.waveform.n_bins, p
            ).max(axis=1)
            hists = np.empty_like(sig)
            amb_est = np.full((K, n), self.ambient_mean)
            # per-frame noise streams: a frame never depends on its batch
            for k in range(K):
                rng = self._noise_rng(words[k]) if p.waveform.noise else None
                hists[k] = draw_counts(sig[k], self.ambient_mean, rng)
                amb_est[k] = ambient_estimate(
                    self.ambient_mean, p.waveform.n_bins, n, rng
                )
            nb = p.waveform.n_bins
            out = waveform_readout(
                hists.reshape(K * n, nb),
                None
                if traced["alias"] is None
                else (traced["alias"] * self.signal_per_fraction).reshape(K * n, nb),
                sig.reshape(K * n, nb),
                self.ambient_mean,
                self.tracer.sigma_bins,
                p,
                np.tile(self.offset, K),
                np.tile(self.scale, K),
                None,
                self.path_factor,
                ambient_est=amb_est.ravel(),
            )
        ring_meta = self.ring.as_dict()
        frames = []
        for k in range(K):
            sl = slice(k * n, (k + 1) * n)
            table = {
                "beam_id": self._beam_id.copy(),
                "phi_deg": self._phi_deg.copy(),
                "range_m": out["range_m"][sl],
                "status": out["status"][sl],
                "signal": out["signal"][sl],
                "ambient": out["ambient"][sl],
                "sigma_m": out["sigma_m"][sl],
                **truth[k],
            }
            meta = {
                "ring_head": ring_meta,
                "preset": p.name,
                "preset_config": self._preset_dict,
                "no_return_value": p.firmware.no_return_value_m,
                "T_world_from_robot": T[k].copy(),
                "seed": _seed_meta(sss[k]),
                "histogram": hists[k],
                "histogram_bin_m": None if p.exact else p.waveform.bin_m,
                "detections_per_pulse_max": float(per_pulse[k]),
                "serials": self.serials,
            }
            frames.append(RangeFrame(table=table, meta=meta))
        return frames

    def _truth_batch(self, T, traced) -> list[dict]:
        """The truth columns of each frame: ``truth_fn`` per frame, or the central rays at once
        (``wall`` on a hit, ``nothing`` on a miss)."""
        if self.truth_fn is not None:
            return [self._truth_from_fn(Tk) for Tk in T]
        ct = traced["centre_t"]
        hit = np.isfinite(ct)
        rng_m = np.where(hit, ct, np.inf)
        kind = np.where(hit, "wall", "nothing").astype(str)
        inc = np.where(
            hit, np.degrees(np.arccos(np.clip(traced["centre_cos"], 0, 1))), np.nan
        )
        return [
            {"true_range_m": rng_m[k], "hit_kind": kind[k], "incidence_deg": inc[k]}
            for k in range(len(T))
        ]

    def _truth_from_fn(self, T) -> dict:
        R, t = T[:3, :3], T[:3, 3]
        tr = self.truth_fn(self.geom["centre_o"] @ R.T + t, self.geom["centre_d"] @ R.T)
        kinds = np.asarray(tr["hit_kind"]).astype(str)
        bad = sorted(set(kinds) - set(HIT_KINDS))
        if bad:
            raise ConfigError("tof.truth_fn", "hit_kind", bad, f"values in {HIT_KINDS}")
        return {
            "true_range_m": np.asarray(tr["true_range_m"], dtype=np.float64),
            "hit_kind": kinds,
            "incidence_deg": np.asarray(tr["incidence_deg"], dtype=np.float64),
        }


def simulate_frame(
    scene, ring: RingHead, pose: np.ndarray, preset, seed, truth_fn=None, serials=None
) -> RangeFrame:
    """One frame of a ToF ring: see :class:`ToFSimulator` (which to use for trajectories)."""
    return ToFSimulator(
        scene, ring, preset, serials=serials, truth_fn=truth_fn, freeze=False
    )(pose, seed)
