import matplotlib
import numpy as np

from mobman.sim.results import SimulationResult
from mobman.studies.scenarios import run_named
from mobman.viz.figures import _platform_outline, paper_figures, plot_run_paths, plot_run_tracking
from mobman.viz.geometry import platform_footprint_m


def test_paper_figures_are_written_without_touching_the_matplotlib_backend(paper_cases, tmp_path):
    backend = matplotlib.get_backend()
    paths = paper_figures(list(paper_cases.values()), tmp_path)
    assert [p.name[:4] for p in paths] == ["fig3", "fig4", "fig5", "fig6", "fig7", "fig8"]
    assert all(p.stat().st_size > 10_000 for p in paths)  # real plots, not empty canvases
    assert matplotlib.get_backend() == backend


def test_run_figures_are_written(paper_cases, tmp_path):
    res = paper_cases["case_i"]
    assert plot_run_paths(res, tmp_path / "a.png").stat().st_size > 10_000
    assert plot_run_tracking(res, tmp_path / "b.png").stat().st_size > 10_000


def test_runs_without_an_outline_in_their_metadata_get_the_robot_footprint(tiago, tmp_path):
    """TIAGo's runs carry no chassis outline; the figures draw the footprint of its visual geometry
    (the one the animation draws), and nothing when the result has no robot (a loaded log)."""
    res = run_named("tiago", "circle", "full", duration_s=0.05)
    assert "platform_outline_m" not in res.metadata
    poly = _platform_outline(res)
    x0, x1, y0, y1 = platform_footprint_m(tiago)
    assert poly is not None and poly.shape == (5, 2)
    np.testing.assert_allclose(poly.min(axis=0), [x0, y0])
    np.testing.assert_allclose(poly.max(axis=0), [x1, y1])
    assert 0.2 < x1 - x0 < 1.0 and 0.2 < y1 - y0 < 1.0  # TIAGo's base is about 0.54 m across
    saved = res.save(tmp_path, "run")
    assert _platform_outline(SimulationResult.load(saved.npz)) is None
    assert plot_run_paths(res, tmp_path / "a.png").stat().st_size > 10_000
