"""Write the synthetic drives of the validation corpus (validation/README.md).

    python tools/make_drives.py --seed 2026 --out validation/drives/synthetic

writes every drive below into --out and the deliberately extreme ones into --extreme-out
(default: the folder "extreme" beside --out). The output is a function of the seed alone:
test/tools/test_make_drives.py checks that the committed files are what this writes with
the documented seed 2026. Each drive draws from its own stream (seed, index), so adding
a drive at the end changes no other file. Speed and grade come from tools/drive_profiles.py.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import drive_profiles as dp  # noqa: E402  (a sibling module, not an installed package)

SEED = 2026
Rng = np.random.Generator
Grade = Callable[[dp.Array], dp.Array]  # grade on the distance grid
Built = tuple[dp.Profile, Grade]


@dataclass(frozen=True)
class Drive:
    """One synthetic drive: its name, how it is sampled, and how it is built."""

    name: str
    step: str  # "1", "0.5", "0.1" (seconds) or "jitter" (1 s +- 0.4 s, to 1 ms)
    build: Callable[[Rng], Built]
    extreme: bool = False


def flat(s: dp.Array) -> dp.Array:
    return np.zeros_like(s)


def hills(rng: Rng, std: float, corr_m: float) -> Grade:
    """Random rolling hills; drawn when the grade is evaluated, after the speed."""
    return lambda s: dp.limit(dp.rolling(rng, s, std, corr_m))


def urban(minutes: float, idle_s: tuple[float, float] = (5.0, 40.0)) -> Callable[[Rng], Built]:
    def build(rng: Rng) -> Built:
        p = dp.Profile()
        while p.duration < minutes * 60:
            dp.urban_trip(p, rng, idle_s)
        dp.idle(p, rng, 5.0, 20.0)  # so that the last sample is at rest
        return p, flat

    return build


def with_grade(build: Callable[[Rng], Built], std: float, corr_m: float) -> Callable[[Rng], Built]:
    def both(rng: Rng) -> Built:
        p, _ = build(rng)
        return p, hills(rng, std, corr_m)

    return both


def suburban(minutes: float) -> Callable[[Rng], Built]:
    def build(rng: Rng) -> Built:
        p = dp.Profile()
        while p.duration < minutes * 60:
            dp.suburban_trip(p, rng)
        dp.idle(p, rng, 5.0, 20.0)
        return p, flat

    return build


def motorway(v_kmh: float, minutes: float) -> Callable[[Rng], Built]:
    """Pull away, on-ramp, motorway for `minutes`, off-ramp, stop."""

    def build(rng: Rng) -> Built:
        p = dp.Profile()
        dp.idle(p, rng, 5.0, 20.0)
        dp.motorway(p, rng, v_kmh, minutes * 60)
        dp.leave_motorway(p, rng)
        dp.idle(p, rng, 5.0, 20.0)
        return p, flat

    return build


def motorway_short(rng: Rng) -> Built:
    """Under 10 minutes: on-ramp, four minutes at 110 km/h, off-ramp."""
    p = dp.Profile()
    dp.idle(p, rng, 5.0, 20.0)
    p.go(110.0 * dp.KMH, 1.0, 0.8)
    dp.cruise(p, rng, 110.0 * dp.KMH, 240.0, 1.4)
    dp.leave_motorway(p, rng)
    dp.idle(p, rng, 5.0, 20.0)
    return p, flat


def congested(rng: Rng) -> Built:
    p = dp.Profile()
    dp.idle(p, rng, 5.0, 20.0)
    dp.motorway(p, rng, 120.0, 600.0)
    p.go(30.0 * dp.KMH, 1.0, 0.8)
    p.go(0.0, 1.2, 1.0)
    dp.jam(p, rng, 900.0)
    dp.motorway(p, rng, 120.0, 900.0)
    dp.leave_motorway(p, rng)
    dp.idle(p, rng, 5.0, 20.0)
    return p, hills(rng, 0.01, 1000.0)


def commute(std: float, corr_m: float) -> Callable[[Rng], Built]:
    """Town, a suburban road, 20 minutes of motorway, town again."""

    def build(rng: Rng) -> Built:
        p = dp.Profile()
        while p.duration < 480:
            dp.urban_trip(p, rng, (5.0, 40.0))
        dp.suburban_trip(p, rng)
        dp.motorway(p, rng, 120.0, 1200.0)
        dp.leave_motorway(p, rng)
        end = p.duration + 360
        while p.duration < end:
            dp.urban_trip(p, rng, (5.0, 40.0))
        dp.idle(p, rng, 5.0, 20.0)
        return p, hills(rng, std, corr_m)

    return build


def _distance_at(p: dp.Profile, t: float) -> float:
    return float(p.sample(np.array([t]))[1][0])


def pass_road(descent_first: bool) -> Callable[[Rng], Built]:
    """Town, then a mountain road over a pass: 12 km at 5-8 % up and 12 km down (or down
    first, from a start at the top), then town; hairpins slow the car to 25-35 km/h."""

    def build(rng: Rng) -> Built:
        p = dp.Profile()
        while p.duration < 300:
            dp.urban_trip(p, rng, (5.0, 30.0))
        road_start = _distance_at(p, p.duration)
        p.hold(2.0)
        dp.mountain_road(p, rng, 60.0, 4500.0, 30.0)
        p.go(0.0, 1.2, 1.0)
        end = p.duration + 300
        while p.duration < end:
            dp.urban_trip(p, rng, (5.0, 30.0))
        dp.idle(p, rng, 5.0, 20.0)
        first = -1.0 if descent_first else 1.0

        def grade(s: dp.Array) -> dp.Array:
            g = dp.plateau(s, road_start + 1000.0, 12000.0, first * 0.065)
            g += dp.plateau(s, road_start + 13000.0, 12000.0, -first * 0.065)
            g += dp.rolling(rng, s, 0.006, 150.0)
            return dp.limit(g)

        assert _distance_at(p, p.duration) > road_start + 26000.0, "road too short for the pass"
        return p, grade

    return build


def motorway_climb(rng: Rng) -> Built:
    """130 km/h; 10 km in, a 9 km climb at about 5.5 %, then 9 km down at about 5.5 %."""
    p, _ = motorway(130.0, 50.0)(rng)

    def grade(s: dp.Array) -> dp.Array:
        g = dp.plateau(s, 10000.0, 9000.0, 0.055, ramp_m=800.0)
        g += dp.plateau(s, 19000.0, 9000.0, -0.055, ramp_m=800.0)
        return dp.limit(g + dp.rolling(rng, s, 0.004, 600.0))

    return p, grade


def delivery_day(rng: Rng) -> Built:
    """3.5 hours of deliveries: a drop every 2-4 urban micro-trips (2-6 min at the kerb),
    now and then a suburban link to the next district."""
    p = dp.Profile()
    while p.duration < 12300:
        for _ in range(int(rng.integers(2, 5))):
            dp.urban_trip(p, rng, (5.0, 40.0))
        dp.idle(p, rng, 120.0, 360.0)
        if rng.random() < 0.2:
            dp.suburban_trip(p, rng)
    p.hold(12600 - p.duration)
    return p, hills(rng, 0.03, 300.0)


def long_haul(rng: Rng) -> Built:
    """5.5 hours: town, motorway at 120-130 km/h, a 10-minute rest stop halfway, motorway,
    town; rolling terrain and two long climbs and descents at 4 %."""
    p = dp.Profile()
    dp.urban_trip(p, rng, (5.0, 20.0))
    dp.motorway(p, rng, 130.0, 9000.0)
    dp.leave_motorway(p, rng)
    p.hold(600.0)
    dp.motorway(p, rng, 120.0, 9000.0)
    dp.leave_motorway(p, rng)
    while p.duration < 19500:
        dp.urban_trip(p, rng, (5.0, 30.0))
    p.hold(max(19800 - p.duration, 10.0))

    def grade(s: dp.Array) -> dp.Array:
        g = dp.rolling(rng, s, 0.012, 1500.0)
        for start in (120e3, 420e3):
            g += dp.plateau(s, start, 7000.0, 0.04, ramp_m=800.0)
            g += dp.plateau(s, start + 7000.0, 7000.0, -0.04, ramp_m=800.0)
        return dp.limit(g)

    return p, grade


def speed_300(rng: Rng) -> Built:
    """Beyond any car here: 300 km/h for three minutes."""
    p = dp.Profile()
    p.hold(10.0)
    p.go(300.0 * dp.KMH, 2.0, 1.0)
    dp.cruise(p, rng, 300.0 * dp.KMH, 180.0, 1.0)
    p.go(0.0, 2.0, 1.0)
    p.hold(10.0)
    return p, flat


def grade_40(rng: Rng) -> Built:
    """A 400 m wall at 40 % grade (0.4 rise/run) in a town drive."""
    p, _ = urban(8.0)(rng)
    return p, lambda s: dp.plateau(s, 1500.0, 400.0, 0.40, ramp_m=50.0)


def launches(rng: Rng) -> Built:
    """Launches at 8 m/s2 to 100 km/h and 9 m/s2 stops: twice what tyres give."""
    p = dp.Profile()
    for _ in range(6):
        p.hold(float(rng.uniform(5.0, 15.0)))
        p.go(100.0 * dp.KMH, 8.0, 40.0)
        p.hold(float(rng.uniform(5.0, 15.0)))
        p.go(0.0, 9.0, 40.0)
    p.hold(10.0)
    return p, flat


DRIVES: tuple[Drive, ...] = (
    Drive("urban_flat_01", "1", urban(20.0)),
    Drive("urban_mild_grade_02", "1", with_grade(urban(25.0), 0.01, 150.0)),
    Drive("hilly_city_01", "1", with_grade(urban(30.0), 0.035, 200.0)),
    Drive("hilly_city_02_0p5s", "0.5", with_grade(urban(20.0), 0.04, 250.0)),
    Drive("hilly_city_irregular", "jitter", with_grade(urban(25.0), 0.04, 200.0)),
    Drive("urban_idle_heavy", "1", urban(25.0, idle_s=(30.0, 120.0))),
    Drive("urban_0p1s", "0.1", with_grade(urban(15.0), 0.015, 150.0)),
    Drive("urban_irregular", "jitter", with_grade(urban(20.0), 0.01, 150.0)),
    Drive("urban_short_07min", "1", urban(5.0)),
    Drive("suburban_01", "1", with_grade(suburban(25.0), 0.015, 400.0)),
    Drive("suburban_rolling_hills", "1", with_grade(suburban(40.0), 0.035, 500.0)),
    Drive("suburban_irregular", "jitter", with_grade(suburban(30.0), 0.02, 400.0)),
    Drive("suburban_0p1s", "0.1", with_grade(suburban(12.0), 0.02, 400.0)),
    Drive("rural_hills_0p5s", "0.5", with_grade(suburban(35.0), 0.05, 600.0)),
    Drive("motorway_100", "1", with_grade(motorway(100.0, 35.0), 0.01, 1000.0)),
    Drive("motorway_120_0p5s", "0.5", with_grade(motorway(120.0, 40.0), 0.01, 1000.0)),
    Drive("motorway_130", "1", with_grade(motorway(130.0, 60.0), 0.008, 1500.0)),
    Drive("motorway_130_climb", "1", motorway_climb),
    Drive("motorway_110_irregular", "jitter", with_grade(motorway(110.0, 30.0), 0.01, 1000.0)),
    Drive("motorway_hilly_irregular", "jitter", with_grade(motorway(120.0, 40.0), 0.03, 800.0)),
    Drive("motorway_short_06min", "1", motorway_short),
    Drive("motorway_congested", "1", congested),
    Drive("commute_mixed_01", "1", commute(0.02, 400.0)),
    Drive("commute_hilly_0p5s", "0.5", commute(0.04, 400.0)),
    Drive("mountain_pass", "1", pass_road(descent_first=False)),
    Drive("mountain_pass_descent_first", "0.5", pass_road(descent_first=True)),
    Drive("delivery_day_3h30", "1", delivery_day),
    Drive("long_haul_motorway_5h30", "1", long_haul),
    Drive("speed_300kmh", "1", speed_300, extreme=True),
    Drive("grade_40pct", "1", grade_40, extreme=True),
    Drive("launch_8mps2", "1", launches, extreme=True),
)


def sample_times(step: str, duration: float, rng: Rng) -> tuple[dp.Array, list[str]]:
    """Sample times up to `duration`, and their exact text (no float repr noise)."""
    if step == "jitter":
        ms = np.arange(int(duration) + 1, dtype=np.int64) * 1000
        ms[1:] += rng.integers(-400, 401, size=ms.size - 1)
        ms = ms[ms <= duration * 1000]
        return ms / 1000.0, [_fmt(m / 1000.0, 3) for m in ms]
    per_s = {"1": 1, "0.5": 2, "0.1": 10}[step]
    k = np.arange(int(duration * per_s) + 1, dtype=np.int64)
    return k / per_s, [_fmt(i / per_s, 1) for i in k]


def _fmt(value: float, digits: int) -> str:
    text = f"{value:.{digits}f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def render(drive: Drive, seed: int, index: int) -> str:
    """The CSV text of one drive: time_s,speed_mps,grade."""
    rng = np.random.default_rng([seed, index])
    profile, grade_fn = drive.build(rng)
    times, time_text = sample_times(drive.step, profile.duration, rng)
    speed, dist = profile.sample(times)
    s_grid = dp.grade_grid(float(dist[-1]))
    grade = np.interp(dist, s_grid, grade_fn(s_grid))
    rows = ["time_s,speed_mps,grade"]
    rows += [
        f"{t},{_fmt(v, 4)},{_fmt(g, 5)}" for t, v, g in zip(time_text, speed, grade, strict=True)
    ]
    return "\n".join(rows) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=SEED)
    parser.add_argument("--out", type=Path, required=True, help="folder for the drives")
    parser.add_argument("--extreme-out", type=Path, help="default: OUT/../extreme")
    args = parser.parse_args(argv)
    extreme_out = args.extreme_out or args.out.parent / "extreme"
    for index, drive in enumerate(DRIVES):
        folder = extreme_out if drive.extreme else args.out
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"{drive.name}.csv"
        path.write_text(render(drive, args.seed, index), encoding="utf-8")
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
