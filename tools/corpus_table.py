"""Write the table of validation drives into validation/README.md, from the files themselves.

    python tools/corpus_table.py            # rewrite the table between the markers
    python tools/corpus_table.py --check    # exit 1 if the table is not what the files give

Figures are of the file as stored (before the loader resamples it onto 1 s): duration is
the last time, distance the trapezoidal integral of speed over the stored samples.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
VALIDATION = ROOT / "validation"
KINDS = ("real", "synthetic", "extreme")
BEGIN = "<!-- corpus table: tools/corpus_table.py writes what follows -->"
END = "<!-- end of corpus table -->"


def _step(t: np.ndarray) -> str:
    """The sample step: one number when uniform, else its range."""
    dt = np.diff(t)
    if np.ptp(dt) < 1e-6:
        return f"{dt[0]:g} s"
    return f"irregular {dt.min():g}-{dt.max():g} s"


def row(path: Path, kind: str) -> tuple[str, float]:
    """One table row, and the duration (for the count of long drives)."""
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    t, v, g = data[:, 0], data[:, 1], data[:, 2]
    distance = float(np.sum(np.diff(t) * (v[1:] + v[:-1]) / 2))
    duration = float(t[-1])
    hours, rest = divmod(round(duration), 3600)
    text = (
        f"| `{kind}/{path.name}` | {kind} | {hours}:{rest // 60:02d}:{rest % 60:02d} "
        f"| {distance / 1000:.2f} | {v.max() * 3.6:.1f} | {np.abs(g).max() * 100:.1f} "
        f"| {_step(t)} |"
    )
    return text, duration


def table() -> str:
    lines = [
        "| file | source | duration h:mm:ss | distance km | max speed km/h | max grade % | step |",
        "|---|---|---|---|---|---|---|",
    ]
    counts = []
    for kind in KINDS:
        files = sorted((VALIDATION / "drives" / kind).glob("*.csv"))
        rows = [row(p, kind) for p in files]
        lines += [r for r, _ in rows]
        long = sum(1 for _, d in rows if d >= 600.0)
        counts.append(f"{kind}: {len(rows)} drives, {long} of them 10 minutes or longer")
    return "\n".join(lines + ["", "; ".join(counts) + "."])


def render(readme: str) -> str:
    head, _, rest = readme.partition(BEGIN)
    _, _, tail = rest.partition(END)
    return f"{head}{BEGIN}\n\n{table()}\n\n{END}{tail}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true")
    args = parser.parse_args(argv)
    path = VALIDATION / "README.md"
    old = path.read_text(encoding="utf-8")
    if BEGIN not in old or END not in old:
        print(f"{path}: the table markers are missing", file=sys.stderr)
        return 1
    new = render(old)
    if args.check:
        if new != old:
            print(f"{path}: table out of date; run python tools/corpus_table.py", file=sys.stderr)
            return 1
        return 0
    path.write_text(new, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
