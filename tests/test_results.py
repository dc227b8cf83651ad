"""docs/results.md, digit for digit.

The page is rendered by ``tools/results.py`` from ``docs/outputs/<key>.txt``, the normalized output of each
section's command. These tests check

* for every section, that the page holds exactly what the script renders from that section's stored output
  (so a hand edit of the page fails, and so does a stored output changed without the page), and that the
  whole page is that rendering;
* that the cheap sections, run again now, print their stored output character for character (numbers to within
  ``NOISE_FLOOR``, 1e-9: rounding's last digits follow the CPU's BLAS kernels), and so render
  the page's section. These are the seed's two cases (``mobman reproduce``, paper mode in closed form), the
  three whole-body runs on the circle (``mobman run`` with the paper robot, TIAGo and the Panda), and the
  interaction study on TIAGo and the fault studies on TIAGo and the paper robot (``mobman interaction``,
  ``mobman faults``): seven commands of 5 to 8 s of CPU each, run two at a time, about 25 s on two free
  cores. None of them prints a wall time once normalized, and each prints the same digits on the compiled
  kernels and in Python;
* that the stored outputs hold no wall time, run rate, backend line or path of a machine, and that
  ``normalize`` takes them out.

The other sections are not rerun here. Together they take several minutes on 2 cores, beyond the minute
this module may take: TIAGo's stress scenarios (24 runs of 10 s), the sim-to-real table (16 runs, half of
them on MuJoCo), the two MuJoCo runs (the limited law on the figure-eight, the avoiding law), the avoidance
scenario (two runs with the clearance rows) and the payload sweep (200 runs). The interaction study on the
paper robot is cheap but not rerun either: two of its runs diverge, and when the one without compensation is
lost depends on rounding (the compiled kernels and Python disagree, see the page). ``python tools/results.py``
reruns them all; the rendering of every section is still checked above.
"""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _load_script():
    spec = importlib.util.spec_from_file_location("mobman_results_script", ROOT / "tools" / "results.py")
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


results = _load_script()
CI = [s for s in results.SECTIONS if s.ci]


@pytest.fixture(scope="module")
def page() -> str:
    return results.DOC.read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def stored() -> dict[str, str]:
    return results.stored_outputs()


@pytest.fixture(scope="module")
def fresh() -> dict[str, str]:
    outputs, _times = results.run_sections(CI, jobs=2)
    return outputs


def test_the_page_is_the_rendering_of_the_stored_outputs(page, stored):
    wanted = results.render(stored)
    assert page == wanted, "docs/results.md is not what tools/results.py renders (run it with --render):\n" + (
        results.diff(wanted, page, ("rendered", "docs/results.md"))
    )


@pytest.mark.parametrize("section", results.SECTIONS, ids=[s.key for s in results.SECTIONS])
def test_each_section_is_its_rendering(section, page, stored):
    found = results.section_texts(page)
    assert section.key in found, f"docs/results.md has no section '## {section.title}'"
    wanted = results.render_section(section, stored[section.key])
    assert found[section.key] == wanted, results.diff(wanted, found[section.key], ("rendered", "docs/results.md"))


def test_the_docstring_names_the_rerun_sections():
    rerun = {s.key for s in CI}
    assert rerun == {
        "reproduce",
        "run_paper_circle",
        "run_tiago_circle",
        "run_panda_circle",
        "interaction_tiago",
        "faults_tiago",
        "faults_paper",
    }, "update this module's docstring with the sections it reruns"


def test_every_section_names_its_command(page):
    for section in results.SECTIONS:
        text = results.section_texts(page)[section.key]
        assert text.splitlines()[2] == "    " + section.command()
        assert section.command().startswith("mobman ")


#: Printed numbers this close are the same result [m, or the number's unit]: at the nanometre level a tracking error
#: is rounding, whose last digits follow the BLAS kernel the CPU selects (TIAGo's torque-saturation case printed
#: 9.41e-08 m on one 2-core machine and 9.4e-08 m on another, from the same commit).
NOISE_FLOOR = 1e-9
NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def _same_up_to_noise(a: str, b: str) -> bool:
    """Whether ``a`` and ``b`` are the same text but for numbers within :data:`NOISE_FLOOR` of each other."""
    if NUMBER.sub("#", a) != NUMBER.sub("#", b):
        return False
    return all(abs(float(x) - float(y)) <= NOISE_FLOOR or x == y for x, y in zip(NUMBER.findall(a), NUMBER.findall(b)))


def test_same_up_to_noise_takes_only_nanometres():
    assert _same_up_to_noise("| 9.41e-08 | 22.2 |", "| 9.4e-08 | 22.2 |")
    assert not _same_up_to_noise("| 9.41e-08 | 22.2 |", "| 9.41e-08 | 22.3 |")
    assert not _same_up_to_noise("| 2.1e-06 |", "| 2.0e-06 |") and not _same_up_to_noise("a 1", "b 1")


@pytest.mark.parametrize("section", CI, ids=[s.key for s in CI])
def test_a_cheap_section_run_again_prints_its_stored_output(section, fresh, stored, page):
    assert _same_up_to_noise(fresh[section.key], stored[section.key]), (
        f"{section.command()} now prints something else than docs/outputs/{section.key}.txt:\n"
        + results.diff(stored[section.key], fresh[section.key], ("stored", "now"))
    )
    rendered = results.render_section(section, fresh[section.key])
    assert _same_up_to_noise(rendered, results.section_texts(page)[section.key])


MACHINE = re.compile(r"runs/s|\bdone in\b|^  backend:|\[us\]|(?<![\w.])/(?:tmp|root|home|work|usr)/", re.MULTILINE)


def test_stored_outputs_hold_nothing_of_the_machine(stored):
    for key, text in stored.items():
        assert not MACHINE.search(text), f"docs/outputs/{key}.txt: {MACHINE.search(text).group(0)!r}"


def test_normalize_takes_out_times_paths_and_timing_columns():
    raw = (
        "  backend: compiled kernels (built)\n"
        "  log: /tmp/x/run/a.npz\n"
        "done in 7.9 s; results in /tmp/x/run/\n"
        "360 runs in 71.4 s: 5.04 runs/s   \n"
        "| case | d [mm] | law median [us] |\n"
        "|---|---|---|\n"
        "| a | 1.0 | 42 |\n"
        "\n"
        "| other | law median [us] |\n"
        "|---|---|\n"
        "| b | 3 |\n\n\n"
    )
    assert results.normalize(raw, "/tmp/x/run", "results/run") == (
        "  log: results/run/a.npz\n"
        "done; results in results/run/\n"
        "360 runs\n"
        "| case | d [mm] |\n"
        "|---|---|\n"
        "| a | 1.0 |\n"
        "\n"
        "| other |\n"
        "|---|\n"
        "| b |\n"
    )


def test_shown_output():
    tables = results.Section("t", "T", ("x",), "intro")
    out = "[1/2] progress\n**caption**\n\n| a |\n|---|\n| 1 |\n  figure: results/t/f.png\n"
    assert results.shown_output(tables, out) == "**caption**\n\n| a |\n|---|\n| 1 |"
    lines = results.Section("l", "L", ("x",), "intro", keep="  case_")
    shown = results.shown_output(lines, "summary\n  case_i: 1\n  case_ii: 2\ndone\n")
    assert shown == "      case_i: 1\n      case_ii: 2"
    with pytest.raises(ValueError, match="no Markdown table"):
        results.shown_output(tables, "no table\n")
