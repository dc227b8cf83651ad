import matplotlib
import numpy as np
import pytest
from matplotlib.figure import Figure

import mobman.viz.figures as viz
from mobman.core.distances.parts import robot_footprint
from mobman.core.distances.shapes import Footprint
from mobman.description.limits import urdf_limits
from mobman.sim.results import SimulationResult
from mobman.studies.scenarios import run_named
from mobman.viz.figures import _platform_outline, paper_figures, plot_run_paths, plot_run_tracking
from mobman.viz.run_limits import plot_run_estimate, plot_run_limits


def test_paper_figures_are_written_without_touching_the_matplotlib_backend(paper_cases, tmp_path):
    backend = matplotlib.get_backend()
    paths = paper_figures(list(paper_cases.values()), tmp_path)
    assert [p.name[:4] for p in paths] == ["fig3", "fig4", "fig5", "fig6", "fig7", "fig8", "pr_e"]
    assert all(p.stat().st_size > 10_000 for p in paths)  # real plots, not empty canvases
    assert matplotlib.get_backend() == backend


def test_run_figures_are_written(paper_cases, tmp_path):
    res = paper_cases["case_i"]
    assert plot_run_paths(res, tmp_path / "a.png").stat().st_size > 10_000
    assert plot_run_tracking(res, tmp_path / "b.png").stat().st_size > 10_000


def test_runs_without_an_outline_in_their_label_get_the_robot_footprint(tiago, tmp_path):
    """TIAGo's runs carry no chassis outline; the figures draw the footprint the clearances use, from the platform's
    collision geometry: TIAGo's round base as a circle (it was drawn as its visual geometry's 0.54 m square, whose
    corners, 0.36 m from the centre, showed near misses that are not there). A loaded log rebuilds its robot."""
    res = run_named("tiago", "circle", "full", duration_s=0.05)
    assert res.info.label.platform_outline_m is None
    poly = _platform_outline(res)
    footprint = robot_footprint(tiago)
    assert len(footprint.vertices_m) == 1  # a circle
    radius = np.linalg.norm(poly - footprint.vertices_m[0], axis=1)
    np.testing.assert_allclose(radius, footprint.radius_m, rtol=1e-12)
    assert 0.2 < footprint.radius_m < 0.3 and poly.shape[0] > 32  # TIAGo's base: 0.54 m across
    saved = res.save(tmp_path, "run")
    np.testing.assert_array_equal(_platform_outline(SimulationResult.load(saved.npz)), poly)
    assert plot_run_paths(res, tmp_path / "a.png").stat().st_size > 10_000


def test_a_grown_polygon_is_drawn_as_its_boundary():
    """A 1 x 0.5 m rectangle grown by 0.1 m: every outline point is 0.1 m from the rectangle, to the chord error."""
    rect = Footprint(((0.0, 0.0), (1.0, 0.0), (1.0, 0.5), (0.0, 0.5)), radius_m=0.1)
    outline = rect.outline_m(points_per_turn=256)
    dx = np.maximum(np.maximum(-outline[:, 0], outline[:, 0] - 1.0), 0.0)
    dy = np.maximum(np.maximum(-outline[:, 1], outline[:, 1] - 0.5), 0.0)
    np.testing.assert_allclose(np.hypot(dx, dy), 0.1, atol=1e-12)
    np.testing.assert_array_equal(outline[0], outline[-1])  # closed
    square = Footprint.rectangle((0.0, 1.0), (0.0, 0.5)).outline_m()
    assert square.shape == (5, 2)


def test_limit_and_estimate_figures_draw_the_ratios_the_log_holds(tmp_path, drawn):
    """The limits figure's curves are the largest |tau| / effort and |nu| / velocity limit per sample, with the limit
    drawn; the estimate figure draws the true and the estimated error (MuJoCo and odometry, when installed)."""
    res = run_named("tiago", "circle", "full", duration_s=0.3, limits="urdf")
    plot_run_limits(res, tmp_path / "limits.png")
    fig = drawn["limits.png"]
    effort, velocity, _, _ = urdf_limits(res.robot).joints.arrays()
    torque = _lines(fig.axes[0])
    curve = next(line for name, line in torque.items() if name.startswith("largest over the joints"))
    np.testing.assert_allclose(curve.get_ydata(), (np.abs(res["tau"]) / effort).max(axis=1))
    assert "the limit" in torque and "kept by the law" in fig.texts[0].get_text()
    rate = next(line for name, line in _lines(fig.axes[1]).items() if name.startswith("largest"))
    np.testing.assert_allclose(rate.get_ydata(), (np.abs(res["nu"]) / velocity).max(axis=1))
    pytest.importorskip("mujoco")
    from mobman.sim.sensing import SensingOptions

    est = run_named("tiago", "circle", "full", duration_s=0.3, plant="mujoco", sensing=SensingOptions(odometry=True))
    plot_run_estimate(est, tmp_path / "estimate.png")
    names = _lines(drawn["estimate.png"].axes[0])
    assert {"true |end effector - path|", "as the robot estimates it"} <= set(names)
    assert drawn["estimate.png"].axes[2].get_ylabel() == "wheel slip at P0 [m/s]"


@pytest.fixture
def drawn(monkeypatch):
    """The figures the plot functions draw, kept instead of only written (name of the file -> Figure)."""
    figures = {}
    save = viz._save

    def keep(fig, path):
        figures[path.name] = fig
        return save(fig, path)

    monkeypatch.setattr(viz, "_save", keep)
    return figures


def _lines(ax):
    return {line.get_label(): line for line in ax.get_lines()}


def test_fig3_draws_the_desired_pr_on_top_and_explains_every_mark(paper_cases, tmp_path, drawn):
    viz.plot_reference_point_paths(list(paper_cases.values()), tmp_path / "fig3.png")
    for ax, res in zip(drawn["fig3.png"].axes, paper_cases.values()):
        lines = _lines(ax)
        desired, actual = lines["desired Pr (end-effector path)"], lines["actual Pr"]
        assert desired.get_zorder() > actual.get_zorder()  # the thin dashed line over the wide band
        assert actual.get_linewidth() > 2 * desired.get_linewidth() and desired.get_linestyle() == "--"
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert "Pr at t = 0" in labels and "platform outline, every 1 s" in labels
        np.testing.assert_allclose(lines["Pr at t = 0"].get_xydata()[0], res["pr"][0])
        assert all(not label.startswith("_") for label in labels)
    fig = drawn["fig3.png"]
    fig.canvas.draw()
    for ax in fig.axes:  # the legends sit below the axes, over no path
        assert ax.get_legend().get_window_extent().y1 <= ax.get_window_extent().y0


def test_fig5_legend_sits_outside_the_axes(paper_cases, tmp_path, drawn):
    viz.plot_pc_trajectories(list(paper_cases.values()), tmp_path / "fig5.png")
    fig = drawn["fig5.png"]
    ax = fig.axes[0]
    fig.canvas.draw()
    assert ax.get_legend().get_window_extent().x0 >= ax.get_window_extent().x1  # right of the axes: covers nothing
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "start of Pc (t = 0)" in labels and "P0, case i" in labels
    inset = ax.child_axes[0]  # the first 1.2 s enlarged: case i's 0.1 m backward move of P0 fills a tenth of it
    x0, x1 = inset.get_xlim()
    case_i = paper_cases["case_i"]
    early = case_i.t <= viz.START_INSET_S
    back = case_i["p0"][0, 0] - case_i["p0"][early, 0].min()
    assert back > 0.05 and back / (x1 - x0) > 0.05


def test_fig6_follows_the_data_and_writes_each_dip(paper_cases, tmp_path, drawn):
    """The cases dip to 96-99 %: the axis spans that (it was 0-100 %, the dips a sliver), 100 % included."""
    viz.plot_manipulability(list(paper_cases.values()), tmp_path / "fig6.png")
    ax = drawn["fig6.png"].axes[0]
    lows = [100 * res["manipulability"].min() / res.info.max_manipulability for res in paper_cases.values()]
    bottom, top = ax.get_ylim()
    assert min(lows) - 1.0 < bottom < min(lows) and 100.0 < top < 101.0
    notes = [t.get_text() for t in ax.texts]
    for lowest in lows:
        assert any(f"min {lowest:.2f} %" in note for note in notes), (lowest, notes)


def test_fig7_puts_each_arm_joint_on_its_own_scale(paper_cases, tmp_path, drawn):
    res = paper_cases["case_i"]
    viz.plot_state_variables(res, tmp_path / "fig7.png")
    fig = drawn["fig7.png"]
    left = next(ax for ax in fig.axes if ax.get_ylabel() == "arm joint theta_1 [rad]")
    right = next(ax for ax in fig.axes if ax.get_ylabel() == "arm joint theta_2 [rad]")
    for ax, column in ((left, 0), (right, 1)):
        lo, hi = ax.get_ylim()
        values = res["arm_q"][:, column]
        assert lo <= values.min() and values.max() <= hi and hi - lo < 4 * (values.max() - values.min()) + 0.1


def test_the_pr_error_figure_lies_on_eq_23_and_marks_e_at_5_s(paper_cases, tmp_path, drawn):
    """Each case's Pr error follows e(t) = v t exp(-2 t) (Kp = Kd = 4, e'(0) = the path speed) to 1 % up to 4 s (the
    1 kHz sampled law departs from the continuous solution by 0.3-0.5 % there; later the error nears the run's floor
    of ~1e-7 m, which the closed form passes), and e(5 s) is written on the figure with the run's value."""
    viz.plot_pr_error(list(paper_cases.values()), tmp_path / "pr.png")
    ax = drawn["pr.png"].axes[0]
    notes = [t.get_text() for t in ax.texts]
    for res in paper_cases.values():
        err = np.linalg.norm(res["y_des"] - res["y"], axis=1)
        k = int(np.searchsorted(res.t, 5.0))
        assert f"e(5 s) = {err[k]:.3g} m" in notes
        expected = 0.5 * res.t * np.exp(-2.0 * res.t)
        window = (res.t > 0.05) & (res.t <= 4.0)
        np.testing.assert_allclose(err[window], expected[window], rtol=0.01)


def test_run_tracking_shows_manipulability_in_percent_with_plain_ticks_and_a_percent_span(tmp_path, drawn):
    res = run_named("tiago", "circle", "full", duration_s=1.0)
    viz.plot_run_tracking(res, tmp_path / "tracking.png")
    fig = drawn["tracking.png"]
    fig.canvas.draw()
    ax = fig.axes[1]
    lo, hi = ax.get_ylim()
    pct = 100 * res["manipulability"] / res.info.max_manipulability
    assert lo <= min(pct.min(), 100.0) and hi >= max(pct.max(), 100.0)
    assert hi - lo >= viz.MIN_PERCENT_SPAN  # w moves by < 0.1 % here: it must read as flat
    assert ax.yaxis.get_offset_text().get_text() == ""
    assert all("e" not in t.get_text() for t in ax.get_yticklabels())


def test_percent_axis_follows_a_curve_that_moves_more_than_its_minimum_span():
    ax = Figure().subplots()
    curve = np.array([60.0, 80.0, 100.0])
    viz._percent_axis(ax, [curve])
    lo, hi = ax.get_ylim()
    assert lo < 60.0 and 100.0 < hi < 110.0


def test_run_paths_draw_every_line_visibly(tmp_path, drawn):
    res = run_named("paper", "circle", "full", duration_s=1.0)
    viz.plot_run_paths(res, tmp_path / "paths.png")
    ax = drawn["paths.png"].axes[0]
    lines = _lines(ax)
    desired, ee, pr = lines["desired end-effector path"], lines["end effector"], lines["Pr"]
    assert desired.get_zorder() > ee.get_zorder() > pr.get_zorder()
    assert pr.get_linewidth() > ee.get_linewidth() > desired.get_linewidth() and pr.get_alpha() < 1.0
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "platform outline, every 1 s" in labels and "end effector at t = 0" in labels
    drawn["paths.png"].canvas.draw()
    assert ax.get_legend().get_window_extent().x0 >= ax.get_window_extent().x1  # outside: over no line


def test_coordination_figure_gives_a_prismatic_joint_its_own_panel_in_mm(tmp_path, drawn):
    runs = {
        law: run_named("tiago", "circle", "full", duration_s=1.0, coordination=law) for law in ("seed", "arm_leads")
    }
    viz.plot_coordination(runs, tmp_path / "coordination.png")
    axes = drawn["coordination.png"].axes
    assert len(axes) == 4
    assert "[rad]" in axes[0].get_ylabel() and "prismatic" in axes[1].get_ylabel()
    torso = runs["arm_leads"]["arm_q"][:, 0]  # TIAGo's torso lift, the first arm joint
    np.testing.assert_allclose(axes[1].get_lines()[1].get_ydata(), 1e3 * np.abs(torso - torso[0]))
    arm = runs["arm_leads"]["arm_q"][:, 1:]
    np.testing.assert_allclose(axes[0].get_lines()[1].get_ydata(), np.abs(arm - arm[0]).max(axis=1))
    assert axes[3].get_ylim()[1] - axes[3].get_ylim()[0] >= viz.MIN_PERCENT_SPAN


def test_the_orientation_figure_draws_the_logged_angle_in_degrees_with_the_tolerance(tmp_path, drawn):
    """A level hand: the top curve is the logged tilt in degrees (floored for the log scale), the verdict's 5 deg
    tolerance drawn; a run without an orientation task is refused in one line."""
    from mobman.errors import InputError
    from mobman.viz.run_limits import ANGLE_FLOOR_DEG, plot_run_orientation

    res = run_named("tiago", "circle", "full", duration_s=0.3, limits="urdf", orientation="level", backend="python")
    plot_run_orientation(res, tmp_path / "orientation.png")
    fig = drawn["orientation.png"]
    lines = _lines(fig.axes[0])
    expected = np.maximum(np.degrees(res["orientation_error_rad"]), ANGLE_FLOOR_DEG)
    np.testing.assert_allclose(lines["the tool axis's tilt"].get_ydata(), expected)
    np.testing.assert_allclose(lines["the verdict's tolerance"].get_ydata(), [5.0, 5.0])
    assert "axis task" in fig.texts[0].get_text()
    with pytest.raises(InputError, match="no orientation task"):
        plot_run_orientation(run_named("tiago", "circle", "full", duration_s=0.05), tmp_path / "none.png")
