"""The repository stands alone: no tracked text file refers to a path outside it (a shared folder next
to the clone, a machine's work or home directory), and no comment cites a tracker issue by its number:
the code says why, the history lives in git (docs/style.md)."""
import os
import re
import subprocess

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SKIP_DIRS = ("generated_c/",)     # generated: its sources are checked by tests/generator/test_generated_c.py

# Built from pieces so that this file does not match itself.
OUTSIDE = re.compile("|".join([
    re.escape("../" + "shared"),              # a folder next to the clone
    re.escape("/" + "work/"),                 # the machine's work tree
    r"/" + r"home/[A-Za-z0-9_.-]+",           # absolute home paths
    r"/" + r"root/",
    r"/" + r"Users/[A-Za-z0-9_.-]+",
]))
ISSUE = re.compile(r"\b" + "iss" + r"ues?\s*#?\d+\b", re.IGNORECASE)


def tracked_text_files():
    """(path, text) of every tracked file outside SKIP_DIRS that is UTF-8 text."""
    out = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=True).stdout
    for rel in out.decode().split("\0"):
        if not rel or rel.startswith(SKIP_DIRS):
            continue
        path = os.path.join(REPO, rel)
        if not os.path.isfile(path):
            continue          # deleted in the work tree, not yet committed
        with open(path, "rb") as fh:
            data = fh.read()
        if b"\0" in data:
            continue          # binary
        try:
            yield rel, data.decode("utf-8")
        except UnicodeDecodeError:
            continue


def outside_paths(text: str) -> list[str]:
    """Lines of ``text`` that name a path outside the repository."""
    return [f"{k}: {line.strip()}" for k, line in enumerate(text.splitlines(), 1) if OUTSIDE.search(line)]


def issue_citations(text: str) -> list[str]:
    """Lines of ``text`` that cite a tracker issue by number."""
    return [f"{k}: {line.strip()}" for k, line in enumerate(text.splitlines(), 1) if ISSUE.search(line)]


@pytest.mark.parametrize("line", ["see ../" + "shared/DESIGN.md §3", "/" + "work/main/robots",
                                  "/" + "home/ana/x.urdf", "/" + "root/.cache/x", "/" + "Users/bo/wbcgen"])
def test_outside_path_is_found(line):
    assert outside_paths(f"ok\n{line}\n") == [f"2: {line}"]


@pytest.mark.parametrize("line", ["# P-HQP (iss" + "ue 4)", "/* Iss" + "ue #12: */", "thresholds of iss" + "ues 4"])
def test_issue_citation_is_found(line):
    assert issue_citations(line) == [f"1: {line}"]


@pytest.mark.parametrize("line", ["docs/design.md §3", "~/.cache/wbcgen/", "robots/towr_isir/robot.toml",
                                  "a tissue 4 cm thick", "issues a warning"])
def test_ordinary_text_passes(line):
    assert not outside_paths(line) and not issue_citations(line)


def test_no_tracked_file_refers_outside_the_repository():
    bad = [f"{rel}:{hit}" for rel, text in tracked_text_files() for hit in outside_paths(text)]
    assert not bad, "paths outside the repository:\n" + "\n".join(bad)


def test_no_tracked_file_cites_an_issue():
    bad = [f"{rel}:{hit}" for rel, text in tracked_text_files() for hit in issue_citations(text)]
    assert not bad, "issue citations (say why instead; history lives in git):\n" + "\n".join(bad)
