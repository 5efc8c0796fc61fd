"""The project explains itself: the documents it ships resolve their links, the case reference is what the
models give, and nothing points outside the project (a design document users never get)."""

import re
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")), ROOT / "CONTRIBUTING.md"]
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def anchors(path: Path) -> set[str]:
    """GitHub's anchors of the headings of a Markdown file."""
    out = set()
    for line in path.read_text(encoding="utf-8").splitlines():
        m = re.match(r"#+\s+(.*)", line)
        if m:
            slug = re.sub(r"[^\w\- ]", "", m.group(1).strip().lower()).replace(" ", "-")
            out.add(slug)
    return out


def relative_links(path: Path) -> list[str]:
    text = re.sub(r"```.*?```", "", path.read_text(encoding="utf-8"), flags=re.S)  # not in code blocks
    return [t for t in LINK.findall(text) if not re.match(r"[a-z]+:", t)]


@pytest.mark.parametrize("document", [d for d in DOCUMENTS if d.exists()], ids=lambda p: p.name)
def test_every_relative_link_resolves(document):
    broken = []
    for target in relative_links(document):
        file, _, anchor = target.partition("#")
        where = (document.parent / file).resolve() if file else document
        if not where.exists():
            broken.append(f"{target}: no such file")
        elif anchor and where.suffix == ".md" and anchor not in anchors(where):
            broken.append(f"{target}: no heading #{anchor}")
    assert not broken, f"{document.relative_to(ROOT)}: " + "; ".join(broken)


def test_the_documents_link_to_the_references():
    readme = relative_links(ROOT / "README.md")
    assert "docs/case-reference.md" in readme and "docs/theory.md" in readme


def test_the_case_reference_is_what_the_models_give():
    run = subprocess.run([sys.executable, str(ROOT / "scripts" / "case_reference.py"), "--check"],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    reference = (ROOT / "docs" / "case-reference.md").read_text(encoding="utf-8")
    for field in ("`element_length`", "`axles`", "`design_speed`", "`damping_ratio`"):
        assert field in reference
    assert "| `load` | number | N | required | > 0 |" in reference  # unit, default, constraint of a field
    assert "| `x` | number | m | required | ≥ 0 |" in reference


def test_nothing_points_outside_the_project():
    tracked = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    offenders = []
    for name in tracked.split():
        path = ROOT / name
        if path.suffix not in (".py", ".md", ".json", ".js", ".html", ".toml", ".txt", ".yml", "") or \
                not path.is_file() or name.startswith("app/dashboard/static/"):
            continue
        text = path.read_text(encoding="utf-8", errors="replace")
        if "DES" + "IGN.md" in text or "../" + "shared" in text or "shared/" + "spec" in text:
            offenders.append(name)
    assert not offenders, offenders
