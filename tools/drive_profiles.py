"""Building blocks of the synthetic drives (tools/make_drives.py): speed and road grade.

Speed is built from jerk-limited transitions, so acceleration is piecewise linear in time
and speed and distance are exact at any sample time (0.1 s, 1 s or jittered grids all
come from one profile). Grade is a function of distance along the road, so a climb is as
long in km whatever the speed on it. numpy only; every random draw comes from the
Generator passed in, which makes a drive a function of its seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]
KMH = 1.0 / 3.6

#: Limits every synthetic drive outside extreme/ keeps (test/tools/test_make_drives.py).
A_MAX = 2.5  # m/s2, |acceleration|
JERK_MAX = 2.5  # m/s3, |jerk| of every ramp
GRADE_MAX = 0.08  # rise/run


@dataclass
class Profile:
    """Acceleration knots (t, a), linear in between; speed starts at 0."""

    t: list[float] = field(default_factory=lambda: [0.0])
    a: list[float] = field(default_factory=lambda: [0.0])
    v_now: float = 0.0  # speed at the last knot, kept exactly rather than re-integrated

    @property
    def duration(self) -> float:
        return self.t[-1]

    def _knot(self, dt: float, a: float) -> None:
        self.t.append(self.t[-1] + dt)
        self.a.append(a)

    def hold(self, seconds: float) -> None:
        """Constant speed (an idle period when stopped)."""
        if seconds > 0.0:
            self._knot(seconds, 0.0)

    def go(self, v_target: float, a_max: float, jerk: float) -> None:
        """S-curve from the present speed to v_target: jerk ramps, then constant a."""
        dv = v_target - self.v_now
        if abs(dv) < 1e-9:
            return
        sign = math.copysign(1.0, dv)
        if abs(dv) >= a_max * a_max / jerk:
            t_j = a_max / jerk
            t_c = abs(dv) / a_max - t_j
            self._knot(t_j, sign * a_max)
            self._knot(t_c, sign * a_max)
            self._knot(t_j, 0.0)
        else:
            peak = math.sqrt(abs(dv) * jerk)
            self._knot(peak / jerk, sign * peak)
            self._knot(peak / jerk, 0.0)
        self.v_now = v_target

    def sample(self, times: Array) -> tuple[Array, Array]:
        """Speed and distance at the given times (exact piecewise quadratic and cubic)."""
        t = np.asarray(self.t)
        a = np.asarray(self.a)
        h = np.diff(t)
        slope = np.divide(np.diff(a), h, out=np.zeros_like(h), where=h > 0)
        v = np.concatenate([[0.0], np.cumsum(0.5 * (a[:-1] + a[1:]) * h)])
        s_inc = v[:-1] * h + a[:-1] * h**2 / 2 + slope * h**3 / 6
        s = np.concatenate([[0.0], np.cumsum(s_inc)])
        i = np.clip(np.searchsorted(t, times, side="right") - 1, 0, h.size - 1)
        tau = times - t[i]
        speed = v[i] + a[i] * tau + slope[i] * tau**2 / 2
        dist = s[i] + v[i] * tau + a[i] * tau**2 / 2 + slope[i] * tau**3 / 6
        return np.maximum(speed, 0.0), dist


# Micro-trips: each starts and ends at rest unless said otherwise.


def idle(p: Profile, rng: np.random.Generator, lo: float, hi: float) -> None:
    """A stop: traffic light, junction, delivery."""
    p.hold(float(rng.uniform(lo, hi)))


def cruise(
    p: Profile, rng: np.random.Generator, v_mean: float, seconds: float, sigma: float
) -> None:
    """Driving around v_mean for about `seconds`: small, gentle speed changes, at most
    one sigma above v_mean (a limit is seldom passed by much) and two below."""
    end = p.duration + seconds
    while p.duration < end:
        target = v_mean + sigma * float(np.clip(rng.normal(), -2.0, 1.0))
        p.go(max(target, 1.0), float(rng.uniform(0.15, 0.5)), 0.5)
        p.hold(float(rng.uniform(4.0, 25.0)))


def urban_trip(p: Profile, rng: np.random.Generator, idle_s: tuple[float, float]) -> None:
    """Stop, pull away to a 30-50 km/h peak, perhaps a turn, stop again."""
    idle(p, rng, *idle_s)
    p.go(float(rng.uniform(30.0, 50.0)) * KMH, float(rng.uniform(1.0, 2.0)), rng.uniform(1, 2))
    cruise(p, rng, p.v_now, float(rng.uniform(5.0, 50.0)), 1.0)
    if rng.random() < 0.35:
        p.go(float(rng.uniform(12.0, 22.0)) * KMH, float(rng.uniform(1.0, 1.8)), 1.5)
        p.hold(float(rng.uniform(2.0, 6.0)))
        p.go(float(rng.uniform(30.0, 48.0)) * KMH, float(rng.uniform(0.9, 1.6)), 1.5)
        cruise(p, rng, p.v_now, float(rng.uniform(5.0, 30.0)), 1.0)
    p.go(0.0, float(rng.uniform(1.0, 2.2)), float(rng.uniform(1.0, 2.0)))


def suburban_trip(p: Profile, rng: np.random.Generator) -> None:
    """Stop, accelerate to 60-90 km/h, cruise for minutes with a slowdown or two, stop."""
    idle(p, rng, 5.0, 45.0)
    v_top = float(rng.uniform(60.0, 90.0)) * KMH
    p.go(v_top, float(rng.uniform(0.9, 1.6)), float(rng.uniform(0.8, 1.5)))
    for _ in range(int(rng.integers(1, 4))):
        cruise(p, rng, v_top, float(rng.uniform(40.0, 150.0)), 1.2)
        p.go(float(rng.uniform(35.0, 50.0)) * KMH, float(rng.uniform(0.8, 1.5)), 1.0)
        p.hold(float(rng.uniform(2.0, 10.0)))
        p.go(v_top, float(rng.uniform(0.8, 1.4)), 1.0)
    p.go(0.0, float(rng.uniform(1.0, 2.0)), float(rng.uniform(1.0, 1.8)))


def motorway(p: Profile, rng: np.random.Generator, v_cruise_kmh: float, seconds: float) -> None:
    """From the present speed up to cruise (an on-ramp), then cruise with traffic."""
    v_cruise = v_cruise_kmh * KMH
    p.go(v_cruise, float(rng.uniform(0.9, 1.3)), 0.8)
    end = p.duration + seconds
    while p.duration < end:
        cruise(p, rng, v_cruise, float(rng.uniform(120.0, 600.0)), 1.4)
        if rng.random() < 0.5:  # traffic ahead: slow down, follow, speed up again
            p.go(float(rng.uniform(70.0, 95.0)) * KMH, float(rng.uniform(0.4, 1.2)), 0.8)
            cruise(p, rng, p.v_now, float(rng.uniform(20.0, 90.0)), 0.8)
            p.go(v_cruise, float(rng.uniform(0.4, 0.9)), 0.6)


def leave_motorway(p: Profile, rng: np.random.Generator) -> None:
    """Off-ramp: down to 50 km/h, then to a stop."""
    p.go(50.0 * KMH, float(rng.uniform(0.8, 1.5)), 0.8)
    p.hold(float(rng.uniform(5.0, 20.0)))
    p.go(0.0, float(rng.uniform(1.0, 1.8)), 1.2)


def jam(p: Profile, rng: np.random.Generator, seconds: float) -> None:
    """Stop-and-go: crawl to 5-25 km/h and stop, over and over."""
    end = p.duration + seconds
    while p.duration < end:
        p.go(float(rng.uniform(5.0, 25.0)) * KMH, float(rng.uniform(0.5, 1.2)), 1.0)
        p.hold(float(rng.uniform(2.0, 12.0)))
        p.go(0.0, float(rng.uniform(0.6, 1.4)), 1.0)
        idle(p, rng, 2.0, 20.0)


def mountain_road(
    p: Profile, rng: np.random.Generator, v_kmh: float, seconds: float, hairpin_kmh: float
) -> None:
    """A winding road: cruise at v_kmh, slowing for a hairpin every 30-90 s."""
    end = p.duration + seconds
    while p.duration < end:
        p.go(v_kmh * KMH * float(rng.uniform(0.85, 1.1)), float(rng.uniform(0.6, 1.2)), 1.0)
        cruise(p, rng, p.v_now, float(rng.uniform(20.0, 70.0)), 1.0)
        p.go(hairpin_kmh * KMH * float(rng.uniform(0.8, 1.2)), float(rng.uniform(1.0, 1.8)), 1.2)
        p.hold(float(rng.uniform(2.0, 6.0)))


# Grade as a function of distance, on a 10 m grid.

GRADE_STEP_M = 10.0


def grade_grid(length_m: float) -> Array:
    """Distances of the grade grid, covering the whole drive."""
    return np.arange(int(length_m / GRADE_STEP_M) + 2, dtype=np.float64) * GRADE_STEP_M


def rolling(rng: np.random.Generator, s: Array, std: float, corr_m: float) -> Array:
    """Smooth random hills: white noise through a Gaussian filter, scaled to `std`."""
    width = corr_m / GRADE_STEP_M
    half = int(3 * width)
    k = np.exp(-0.5 * (np.arange(-half, half + 1) / width) ** 2)
    noise = rng.normal(size=s.size + 2 * half)
    hills = np.convolve(noise, k / k.sum(), mode="valid")
    return hills * (std / float(np.std(hills)))


def plateau(s: Array, start_m: float, length_m: float, grade: float, ramp_m: float = 400.0):
    """A climb (grade > 0) or descent of constant grade with raised-cosine ends."""
    up = np.clip((s - start_m) / ramp_m, 0.0, 1.0)
    down = np.clip((start_m + length_m - s) / ramp_m, 0.0, 1.0)
    return grade * 0.25 * (1 - np.cos(np.pi * up)) * (1 - np.cos(np.pi * down))


def limit(g: Array, g_max: float = GRADE_MAX) -> Array:
    """Clip to the stated limit (a road steeper than 8 % is an extreme case)."""
    return np.clip(g, -g_max, g_max)
