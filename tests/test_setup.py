"""The README's Quick start: two commands, naming a set-up script that exists, never sudo, pinned.

Checked without network: the commands' text, the script's modes, that CI runs the second command,
that constraints.txt pins every dependency of pyproject.toml (and its extras) to a version inside
pyproject's range, and that ``MOBMAN_REQUIRE_BROWSER=1`` turns a skipped browser test module into an error.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

tomllib = pytest.importorskip("tomllib")  # Python 3.11+

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = "tools/setup.sh"


def quick_start_commands(readme: str) -> list[str]:
    """The shell commands of the README's "Quick start" section: its indented or fenced code lines."""
    match = re.search(r"^## Quick start\n(.*?)(?=^## |\Z)", readme, re.MULTILINE | re.DOTALL)
    assert match, "README.md has no '## Quick start' section"
    section = match.group(1)
    fenced = re.findall(r"^```[^\n]*\n(.*?)^```", section, re.MULTILINE | re.DOTALL)
    lines = [ln for block in fenced for ln in block.splitlines()]
    rest = re.sub(r"^```[^\n]*\n.*?^```", "", section, flags=re.MULTILINE | re.DOTALL)
    lines += [ln[4:] for ln in rest.splitlines() if ln.startswith("    ")]
    commands = [ln.split(" #")[0].strip() for ln in lines]
    return [c for c in commands if c and not c.startswith("#")]


def pins(text: str) -> dict[str, str]:
    """constraints.txt's ``name==version`` lines, by canonical name; any other line is an error."""
    out = {}
    for line in text.splitlines():
        line = line.split("#")[0].strip()
        if not line:
            continue
        name, sep, version = line.partition("==")
        assert sep and version and " " not in version, f"not an exact pin: {line!r}"
        out[canonicalize_name(name)] = version
    return out


def unpinned(requirements: list[str], pinned: dict[str, str]) -> list[str]:
    """The requirements (other than mobman's own extras) with no pin, or whose pin is outside their range."""
    bad = []
    for text in requirements:
        req = Requirement(text)
        name = canonicalize_name(req.name)
        if name == "mobman":
            continue
        if name not in pinned or not req.specifier.contains(pinned[name], prereleases=True):
            bad.append(text)
    return bad


@pytest.fixture(scope="module")
def commands() -> list[str]:
    return quick_start_commands((ROOT / "README.md").read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def test_quick_start_parser():
    readme = "# x\n\n## Quick start\n\nText:\n\n    bash a.sh one   # comment\n\n```\nb c\n```\n\n## Next\n\n    d\n"
    assert quick_start_commands(readme) == ["b c", "bash a.sh one"]
    with pytest.raises(AssertionError, match="no '## Quick start'"):
        quick_start_commands("# x\n")


def test_quick_start_is_two_commands_of_the_setup_script(commands):
    assert len(commands) == 2, commands
    patterns = re.search(r"^case \$mode in\n\s*([\w| ]+)\)", (ROOT / SCRIPT).read_text(), re.MULTILINE)
    assert patterns, f"{SCRIPT} has no 'case $mode in' with its modes"
    modes = {m.strip() for m in patterns.group(1).split("|")}
    for command in commands:
        words = shlex.split(command)
        assert words[:2] == ["bash", SCRIPT], command
        assert (ROOT / words[1]).is_file()
        assert words[2] in modes, f"{command}: {SCRIPT} has no mode {words[2]!r} (it has {sorted(modes)})"
    assert [shlex.split(c)[2] for c in commands] == ["reproduce", "test"]


def test_the_script_runs_the_main_job_and_the_readme_test_command():
    text = (ROOT / SCRIPT).read_text()
    assert text.startswith("#!/usr/bin/env bash\n") and "\nset -euo pipefail\n" in text
    assert "mobman reproduce --out results/" in text
    assert "python -m pytest" in text
    assert "-c constraints.txt" in text


@pytest.mark.parametrize("path", [SCRIPT, ".ci/install", ".ci/run"])
def test_no_sudo(path):
    text = (ROOT / path).read_text()
    assert not re.search(r"\bsudo\b", text), f"{path} mentions sudo"


def test_ci_runs_the_second_command(commands):
    lines = [ln.split("#")[0].strip() for ln in (ROOT / ".ci" / "run").read_text().splitlines()]
    assert commands[1] in lines
    assert "export MOBMAN_REQUIRE_NATIVE=1" in lines
    assert "export MOBMAN_REQUIRE_BROWSER=1" in lines
    assert lines.index("export MOBMAN_REQUIRE_NATIVE=1") < lines.index(commands[1])


def test_pin_checks_can_fail():
    assert pins("# c\nnumpy==2.4.6  # x\nPyYAML==6.0.3\n") == {"numpy": "2.4.6", "pyyaml": "6.0.3"}
    with pytest.raises(AssertionError, match="not an exact pin"):
        pins("numpy>=2\n")
    assert unpinned(["numpy>=2.0", "scipy>=1.11", "mobman[test]"], {"numpy": "1.26.4"}) == ["numpy>=2.0", "scipy>=1.11"]


def test_constraints_pin_every_dependency(pyproject):
    pinned = pins((ROOT / "constraints.txt").read_text(encoding="utf-8"))
    project = pyproject["project"]
    assert project["dependencies"]
    assert unpinned(project["dependencies"], pinned) == []
    for extra in ("dev", "test", "bench", "native", "cluster"):
        assert unpinned(project["optional-dependencies"][extra], pinned) == [], extra


@pytest.mark.parametrize("required", [False, True])
def test_require_browser_turns_a_browser_skip_into_an_error(tmp_path, required):
    (tmp_path / "conftest.py").write_text((ROOT / "tests" / "conftest.py").read_text())
    (tmp_path / "test_fake_browser.py").write_text(
        "import pytest\npytest.skip('no chromium here', allow_module_level=True)\n\ndef test_x():\n    pass\n"
    )
    (tmp_path / "test_other.py").write_text("def test_y():\n    pass\n")
    env = {k: v for k, v in os.environ.items() if k != "MOBMAN_REQUIRE_BROWSER"}
    if required:
        env["MOBMAN_REQUIRE_BROWSER"] = "1"
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-q", str(tmp_path)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    if required:
        assert proc.returncode != 0 and "no chromium here" in proc.stdout, proc.stdout
    else:
        assert proc.returncode == 0 and "1 passed, 1 skipped" in proc.stdout, proc.stdout
