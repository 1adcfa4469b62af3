"""Events in the recording: the still part and its noise, the release, the impacts, the phases.

All detections use the time stamps and the signals only (no wall clock, no sample counts), so
a recording at 100 Hz and the same motion at 1 kHz give the same events:

* direction of the roll: the sign of the largest smoothed gyro_x;
* release: the last time before the fall where the smoothed roll rate is within the still
  noise band; the still part ends 50 ms before it;
* still part: gyro bias and noise (sigma) per channel, accelerometer mean (the tilt at rest);
* impacts: clusters where the specific force leaves the free-rotation range
  (| |f| - g | > IMPACT_ACC) or the roll rate changes faster than gravity can make it
  (|dw/dt| > IMPACT_RATE); C is the first after the release, E the next one;
* phases: A still (held), B release -> C, C impact, D C -> E, E impact, F after E.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import uniform_filter1d

from rollover_monitor.diagnosis.errors import RecordingError
from rollover_monitor.diagnosis.motion import tilt_from_gravity

G = 9.80665
SMOOTH_S = 0.02            # s, box smoothing for detection
MIN_STILL_S = 0.5          # s of still data needed before the release
MIN_PEAK_RATE = 0.5        # rad/s: a lateral upset rolls faster than this
IMPACT_ACC = 25.0          # m/s^2 beyond |f| = g: a contact force, not free rotation
IMPACT_RATE = 25.0         # rad/s^2: gravity alone gives at most m g l / I_1 (about 9 rad/s^2)
IMPACT_GAP_S = 0.012       # s: threshold crossings closer than this are one impact
IMPACT_HALF_WIDTH_S = 0.012  # s either side of an impact time counted as the impact window


@dataclass
class Events:
    """What was found in the recording. Times in s (recording time base)."""

    direction: int             # +1 roll onto the right side (gyro_x > 0), -1 onto the left
    t_release: float
    still: tuple               # (t_start, t_end) of the still part
    gyro_bias: np.ndarray      # (3,) rad/s, mean over the still part
    gyro_sigma: np.ndarray     # (3,) rad/s, sample noise
    acc_mean: np.ndarray       # (3,) m/s^2
    acc_sigma: np.ndarray      # (3,)
    tilt: float                # rad, planar roll angle at rest (gravity)
    n_still: int
    impacts: list              # [(t_peak, t_start, t_end, source)] in time order
    t_c: float | None
    t_e: float | None
    t_peak_rate: float
    peak_rate: float

    def phase_windows(self, t_end):
        """Phase name -> (t0, t1) of the data, aligned with the model's phases A-F."""
        w = {'A': self.still, 'B': (self.t_release, self.t_c if self.t_c else t_end)}
        if self.t_c is not None:
            h = IMPACT_HALF_WIDTH_S
            w['B'] = (self.t_release, self.t_c - h)
            w['C'] = (self.t_c - h, self.t_c + h)
            if self.t_e is not None:
                w['D'] = (self.t_c + h, self.t_e - h)
                w['E'] = (self.t_e - h, self.t_e + h)
                w['F'] = (self.t_e + h, t_end)
            else:
                w['D'] = (self.t_c + h, t_end)
        return {k: v for k, v in w.items() if v[1] > v[0]}


def _box(x, n):
    return uniform_filter1d(x, size=max(int(n), 1), axis=0, mode='nearest')


def _sigma(x):
    """Robust sample noise of a channel: MAD of the first differences / sqrt(2)."""
    d = np.diff(x)
    return float(1.4826 * np.median(np.abs(d - np.median(d))) / np.sqrt(2)) if len(d) > 2 else 0.0


def find_events(rec) -> Events:
    t, gyro, acc = rec.t, rec.gyro, rec.acc
    fs = rec.rate
    n_s = max(int(round(SMOOTH_S * fs)), 1)
    gx = _box(gyro[:, 0], n_s)
    usable = ~rec.saturated
    i_peak = int(np.argmax(np.where(usable, np.abs(gx), 0.0)))
    if rec.saturated.any() and np.abs(gx[i_peak]) < np.nanmax(np.abs(gx)):
        i_peak = int(np.argmax(np.abs(gx)))
    peak = float(abs(gx[i_peak]))
    direction = 1 if gx[i_peak] > 0 else -1
    if peak < MIN_PEAK_RATE:
        raise RecordingError(f'{rec.source}: no upset found: the roll rate never exceeds '
                             f'{MIN_PEAK_RATE} rad/s (peak {peak:.3f} rad/s)')
    # Still noise from the first half second (refined over the whole still part below).
    n_head = max(int(0.4 * fs), 5)
    if i_peak <= n_head:
        raise RecordingError(f'{rec.source}: no still part before the release (the roll starts at once)')
    w = direction * gyro[:, 0]
    ws = direction * gx
    bias0 = float(np.median(w[:n_head]))
    sig0 = max(_sigma(w[:n_head]), 1e-4)
    band = max(8 * sig0 / np.sqrt(n_s), 0.01)
    quiet = np.abs(ws[:i_peak] - bias0) <= band
    if not quiet.any():
        raise RecordingError(f'{rec.source}: no still part before the release')
    i_rel = int(np.flatnonzero(quiet)[-1])
    t_release = float(t[i_rel])
    still_end = t_release - 0.05
    i_still = np.flatnonzero(t <= still_end)
    if len(i_still) == 0 or t[i_still[-1]] - t[0] < MIN_STILL_S:
        raise RecordingError(f'{rec.source}: still part before the release is '
                             f'{max(still_end - t[0], 0):.2f} s; at least {MIN_STILL_S} s is needed '
                             f'to measure the tilt and the sensor noise')
    sl = slice(0, int(i_still[-1]) + 1)
    ok = usable[sl]
    if ok.sum() < 0.9 * (sl.stop - sl.start):
        raise RecordingError(f'{rec.source}: saturated samples in the still part before the release')
    g_bias = np.array([np.mean(gyro[sl][ok, j]) for j in range(3)])
    g_sig = np.array([max(_sigma(gyro[sl][ok, j]), 1e-6) for j in range(3)])
    a_mean = np.array([np.mean(acc[sl][ok, j]) for j in range(3)])
    a_sig = np.array([max(_sigma(acc[sl][ok, j]), 1e-6) for j in range(3)])
    if abs(np.linalg.norm(a_mean) - G) > 1.5:
        raise RecordingError(f'{rec.source}: accelerometer at rest reads {np.linalg.norm(a_mean):.2f} m/s^2, '
                             f'not g (REP-145 specific force in m/s^2 expected)')
    tilt = tilt_from_gravity(a_mean, direction)
    # Impacts after the release.
    n_i = max(int(round(0.005 * fs)), 1)
    a_dev = np.abs(np.linalg.norm(_box(acc, n_i), axis=1) - G)
    dwdt = np.gradient(_box(w, max(int(round(0.01 * fs)), 1)), t)
    score = np.maximum(a_dev / IMPACT_ACC, np.abs(dwdt) / IMPACT_RATE)
    score[rec.saturated] = np.maximum(score[rec.saturated], 1.5)   # a saturated burst is an impact
    after = t > t_release
    hot = (score > 1.0) & after
    impacts = []
    for s, e in _clusters(t, hot):
        seg = slice(s, e)
        j = s + int(np.argmax(a_dev[seg]))
        src = 'acc' if a_dev[j] > IMPACT_ACC else 'gyro'
        impacts.append((float(t[j]), float(t[s]), float(t[e - 1]), src))
    t_c = impacts[0][0] if impacts else None
    t_e = impacts[1][0] if len(impacts) > 1 else None
    return Events(direction=direction, t_release=t_release, still=(float(t[0]), float(still_end)),
                  gyro_bias=g_bias, gyro_sigma=g_sig, acc_mean=a_mean, acc_sigma=a_sig, tilt=tilt,
                  n_still=int(ok.sum()), impacts=impacts, t_c=t_c, t_e=t_e,
                  t_peak_rate=float(t[i_peak]), peak_rate=peak)


def _clusters(t, hot):
    idx = np.flatnonzero(hot)
    if len(idx) == 0:
        return []
    out, start, prev = [], idx[0], idx[0]
    for i in idx[1:]:
        if t[i] - t[prev] > IMPACT_GAP_S:
            out.append((start, prev + 1))
            start = i
        prev = i
    out.append((start, prev + 1))
    return out
