"""The figures are fit for print: a 300-dpi PNG and a PDF beside it, a style of its own per
run, the vehicle and cycle in the title, a cumulative-fuel panel, DP's costate spikes kept
off the lambda scale and marked; Table III's Fig. 5 gives DP one name."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pytest
from PIL import Image

from hev_em import cli
from hev_em.analysis import plots, scenarios
from hev_em.sim.run import Run
from hev_em.sim.simulate import simulate
from hev_em.strategy.factory import make_strategy

DATA_PANELS = (1, 3, 4, 5)  # P_em, SOE, fuel, lambda: a line per run


@pytest.fixture(autouse=True)
def _close_figures() -> Iterator[None]:
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def runs(model: Any, nedc_demand: Any) -> list[Run]:
    """Three NEDC runs; the third copies the second with a DP-like costate spike."""
    pi = simulate(model, nedc_demand, make_strategy(model, "ecms-pi"))
    base = simulate(model, nedc_demand, make_strategy(model, "baseline"))
    lam = pi["lambda_gpj"].copy()
    lam[1000:1100] = 50.0 * float(np.median(lam))
    spiked = dataclasses.replace(pi, strategy="dp", signals={**pi.signals, "lambda_gpj": lam})
    return [pi, base, spiked]


def test_png_at_300_dpi_and_a_pdf_beside_it(runs: list[Run], tmp_path: Path) -> None:
    png = plots.plot_run(runs, tmp_path / "fig5.png", "three runs")
    assert png == tmp_path / "fig5.png"
    with Image.open(png) as img:
        assert img.info["dpi"] == pytest.approx((plots.PNG_DPI, plots.PNG_DPI), abs=0.01)
        assert img.size[0] == pytest.approx(plots.WIDTH_IN * plots.PNG_DPI, abs=2)
    pdf = (tmp_path / "fig5.pdf").read_bytes()
    assert pdf.startswith(b"%PDF")
    assert b"/Subtype /Type3" not in pdf, "fonts should be TrueType (pdf.fonttype 42)"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig5.pdf", "fig5.png"]  # no tmp


def test_each_run_has_its_own_line_style_marker_and_colour(runs: list[Run]) -> None:
    assert len({s.linestyle for s in plots.STYLES}) == len(plots.STYLES)
    assert len({s.marker for s in plots.STYLES}) == len(plots.STYLES)
    assert len({s.color for s in plots.STYLES}) == len(plots.STYLES)
    fig = plots.run_figure(runs, labels=["PI", "baseline", "DP"])
    for panel in DATA_PANELS:
        lines = [ln for ln in fig.axes[panel].get_lines() if ln.get_linestyle() != "None"]
        looks = [(ln.get_marker(), ln.get_color()) for ln in lines]
        assert looks == [(plots.style(i).marker, plots.style(i).color) for i in range(3)], panel
    assert len(fig.axes[2].collections) == len(runs)  # an engine-on row per run


def test_names_title_and_cumulative_fuel(runs: list[Run]) -> None:
    fig = plots.run_figure(runs, "a title", ["PI", "baseline", "DP"])
    title = fig.axes[0].get_title()
    assert title == f"{runs[0].vehicle} on {runs[0].cycle}: a title"
    legend = [t.get_text() for t in fig.axes[3].get_legend().get_texts()]
    assert legend == ["PI", "baseline", "DP"]
    fuel = fig.axes[4]
    assert "fuel" in fuel.get_ylabel()
    ends = [float(ln.get_ydata()[-1]) for ln in fuel.get_lines()]
    assert ends == [r.fuel_g for r in runs]
    fuel_legend = [t.get_text() for t in fuel.get_legend().get_texts()]
    names = ["PI", "baseline", "DP"]
    assert fuel_legend == [f"{n}: {r.fuel_g:.1f} g" for n, r in zip(names, runs, strict=True)]
    with pytest.raises(ValueError, match="2 labels for 3 runs"):
        plots.run_figure(runs, labels=["a", "b"])


def test_a_costate_spike_stays_off_scale_and_is_marked(runs: list[Run]) -> None:
    fig = plots.run_figure(runs)
    ax = fig.axes[5]
    top = ax.get_ylim()[1]
    spike = float(np.max(runs[2]["lambda_gpj"])) * 1e5
    pi_max = float(np.max(runs[0]["lambda_gpj"])) * 1e5
    assert pi_max < top < spike, "the law's lambda on scale, the spike beyond it"
    notes = [t.get_text() for t in ax.texts]
    assert notes == [f"off scale, max {spike:.3g}"]
    marks = [ln for ln in ax.get_lines() if ln.get_marker() == "^" and ln.get_linestyle() == "None"]
    assert len(marks) == 1 and len(marks[0].get_xdata()) == 100  # the 100 spiked steps
    calm = plots.run_figure(runs[:2])
    assert len(calm.axes[5].texts) == 0, "nothing is marked when everything is on scale"


def test_table3_fig5_names_dp_once_in_title_and_legend(
    runs: list[Run], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    rows = [
        scenarios.SimRow("Sim1", "baseline", runs[1], None),
        scenarios.SimRow("Sim3", "constant lambda", runs[0], 7.7e-5),
        scenarios.SimRow("Sim4", "PI lambda", runs[0], 8.3e-5),
    ]
    figures: list[Any] = []
    monkeypatch.setattr(scenarios, "table3_rows", lambda model, demand: list(rows))
    monkeypatch.setattr(cli, "_dp_run", lambda model, demand, res: runs[2])
    monkeypatch.setattr(plots, "save_figure", lambda fig, path: figures.append(fig) or path)
    assert cli.main(["table3", "--cycle", "nedc", "--out", str(tmp_path), "--json"]) == 0
    (fig,) = figures
    dp = cli.FIG5_LABELS["Sim2"]
    legend = [t.get_text() for t in fig.axes[3].get_legend().get_texts()]
    assert legend == [cli.FIG5_LABELS[n] for n in ("Sim3", "Sim4", "Sim2")]
    title = fig.axes[0].get_title()
    assert dp in title and "nedc" in title and runs[0].vehicle in title
    assert runs[2].strategy == "dp", "the plot does not rename the runs"
