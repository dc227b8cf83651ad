import matplotlib

from mobman.figures import paper_figures, plot_run_paths, plot_run_tracking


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
