"""``render_mode="rgb_array"``: the three TDB clearance circles, the rotor centre's recent orbit
in each and a force indicator — drawn with NumPy directly (no plotting library), ~1 ms a frame.

Each panel is ``size`` x ``size`` pixels, looking along +z (x right, y up). The grey circle is
the TDB clearance c; the blue trail the last ``trail`` positions of the rotor centre at that
TDB; the dot is the centre now (red while in contact, black otherwise); the orange bar points
radially outwards from the dot towards the contact, its length the step's peak TDB force
relative to 20 kN (full length at 20 kN and above). The strip under the panels is green while
the AMBs are powered, red while the power is off.
"""

from __future__ import annotations

from collections import deque

import numpy as np

FORCE_FULL_SCALE_N = 20e3
_GREY = np.array([150, 150, 150], np.uint8)
_BLUE = np.array([40, 90, 220], np.uint8)
_RED = np.array([220, 30, 30], np.uint8)
_BLACK = np.array([0, 0, 0], np.uint8)
_ORANGE = np.array([255, 140, 0], np.uint8)
_GREEN = np.array([40, 170, 60], np.uint8)


def _line_points(x0: np.ndarray, y0: np.ndarray, x1: np.ndarray, y1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixels along segments (x0, y0) -> (x1, y1), vectorised over segments."""
    n = int(np.ceil(np.max(np.maximum(np.abs(x1 - x0), np.abs(y1 - y0)), initial=0.0))) + 1
    t = np.linspace(0.0, 1.0, n)[None, :]
    xs = x0[:, None] + (x1 - x0)[:, None] * t
    ys = y0[:, None] + (y1 - y0)[:, None] * t
    return xs.ravel(), ys.ravel()


class OrbitRenderer:
    """Keeps the recent orbit and draws frames."""

    def __init__(self, n_tdb: int, clearance: float, size: int = 200, trail: int = 200):
        self.n_tdb, self.clearance, self.size = n_tdb, clearance, size
        self.history: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=trail)
        self.forces = np.zeros(n_tdb)
        self.power_on = True
        self.radius_px = 0.42 * size
        angles = np.linspace(0.0, 2.0 * np.pi, int(2 * np.pi * self.radius_px) + 1)
        c = size / 2
        self._circle = (c + self.radius_px * np.cos(angles), c - self.radius_px * np.sin(angles))

    def clear(self) -> None:
        self.history.clear()

    def record(self, x: np.ndarray, y: np.ndarray, forces: np.ndarray, power_on: bool) -> None:
        self.history.append((np.asarray(x, float).copy(), np.asarray(y, float).copy()))
        self.forces = np.asarray(forces, float).copy()
        self.power_on = bool(power_on)

    def _plot(self, img: np.ndarray, xs: np.ndarray, ys: np.ndarray, colour: np.ndarray, radius: int = 0) -> None:
        h, w = img.shape[:2]
        xi, yi = np.rint(xs).astype(int), np.rint(ys).astype(int)
        for dx in range(-radius, radius + 1):
            for dy in range(-radius, radius + 1):
                if dx * dx + dy * dy > radius * radius:
                    continue
                xx, yy = xi + dx, yi + dy
                ok = (xx >= 0) & (xx < w) & (yy >= 0) & (yy < h)
                img[yy[ok], xx[ok]] = colour

    def frame(self) -> np.ndarray:
        s, strip = self.size, max(4, self.size // 25)
        img = np.full((s + strip, s * self.n_tdb, 3), 255, np.uint8)
        scale = self.radius_px / self.clearance
        c = s / 2
        hist = list(self.history)
        for k in range(self.n_tdb):
            off = k * s
            self._plot(img, self._circle[0] + off, self._circle[1], _GREY, 1)
            if not hist:
                continue
            px = np.array([h[0][k] for h in hist]) * scale + c + off
            py = c - np.array([h[1][k] for h in hist]) * scale
            if len(hist) > 1:
                lx, ly = _line_points(px[:-1], py[:-1], px[1:], py[1:])
                self._plot(img, lx, ly, _BLUE)
            f = self.forces[k]
            x, y = hist[-1][0][k], hist[-1][1][k]
            r = np.hypot(x, y)
            if f > 0 and r > 0:
                length = min(f / FORCE_FULL_SCALE_N, 1.0) * 0.5 * self.radius_px
                ux, uy = x / r, -y / r
                lx, ly = _line_points(np.array([px[-1]]), np.array([py[-1]]), np.array([px[-1] + ux * length]), np.array([py[-1] + uy * length]))
                self._plot(img, lx, ly, _ORANGE, 1)
            self._plot(img, px[-1:], py[-1:], _RED if f > 0 else _BLACK, 3)
        img[s:, :] = _GREEN if self.power_on else _RED
        return img
