"""The manual: a short front door, every docs page in the site's navigation, and no tracked file
that dates a figure by a work period or a tracker number, speaks of who plans the work, or names one machine's
scratch path (a finding says what was measured, with which command, at which commit, on what
machine)."""

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from conftest import REQUIRE_ALL

ROOT = Path(__file__).resolve().parents[1]

# Built from pieces so that this file does not match itself.
HISTORY = [
    (r"\b" + "sess" + r"ions?\b", "a work period"),
    (r"\b" + "iss" + r"ues?\b(?!/)", "a tracker number"),  # (an upstream tracker's URL is a citation)
    (r"\b" + "tick" + r"ets?\b", "a tracker number"),
    (r"\b" + "plan" + r"ners?\b", "who plans the work"),
    (r"(?<![\w.~-])/(?:" + "wo" + r"rk|tmp|scratch|home|root|mnt)/", "a machine's scratch path"),
]


def _tracked() -> list[Path]:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        if REQUIRE_ALL:
            pytest.fail("the history check needs a git checkout (CI runs in one)")
        pytest.skip("not a git checkout")
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    return [ROOT / p for p in out.decode().split("\0") if p]


def test_no_tracked_file_carries_history_or_scratch_paths():
    found = []
    for path in _tracked():
        if not path.is_file():
            continue
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue  # binary (a picture)
        for n, line in enumerate(text.splitlines(), 1):
            for pattern, what in HISTORY:
                if re.search(pattern, line, flags=re.IGNORECASE):
                    found.append(f"{path.relative_to(ROOT)}:{n}: {what}: {line.strip()[:100]}")
    assert found == [], "\n".join(found)


def test_the_patterns_catch_what_they_name():
    """The check above can fail: each pattern finds the thing it names."""
    samples = [
        "measured in " + "sess" + "ion 12",
        "see " + "iss" + "ue 10",
        "left for the " + "plan" + "ners",
        "/" + "wo" + "rk/" + "swe" + "eps/census.sqlite",
        "a " + "tick" + "et",
    ]
    for (pattern, _), sample in zip(HISTORY, [samples[0], samples[1], samples[4], samples[2], samples[3]]):
        assert re.search(pattern, sample, flags=re.IGNORECASE), (pattern, sample)
    assert not re.search(HISTORY[4][0], "src/ode/work/x and ./tmp/y")


def test_readme_is_a_front_door():
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    assert len(lines) <= 250
    assert len(max(lines, key=len)) <= 200  # no one-cell wall of text


def test_every_docs_page_is_in_the_navigation():
    nav = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    listed = set(re.findall(r":\s*([\w/.-]+\.md)\s*$", nav, flags=re.MULTILINE))
    pages = {str(p.relative_to(ROOT / "docs")) for p in (ROOT / "docs").rglob("*.md")}
    assert pages - listed == set() and listed - pages == set()
