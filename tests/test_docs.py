"""The documentation builds: ``mkdocs build --strict`` over docs/ (mkdocs.yml) passes, so no page links a missing
page, file or anchor and no page is left out of the navigation; and every link of the README resolves, to a file
of the repository or to a heading of a docs page.

MkDocs comes with the ``docs`` extra, which the ``test`` extra includes (pyproject.toml). The commands the pages
show are run by tests/test_readme.py.
"""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
LINK = re.compile(r"!?\[[^\]]*\]\(([^()\s]+)\)")


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The site ``mkdocs build --strict`` writes (into a temporary directory, not the repository's site/)."""
    out = tmp_path_factory.mktemp("site")
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--config-file",
                           str(ROOT / "mkdocs.yml"), "--site-dir", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, f"mkdocs build --strict failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-6000:]}"
    return out


def test_mkdocs_build_strict_passes(site):
    pages = sorted(p.relative_to(DOCS).with_suffix("") for p in DOCS.rglob("*.md"))
    assert pages, "no docs pages"
    for page in pages:  # every page built (index.md -> index.html, x.md -> x/index.html)
        html = site / ("index.html" if page.name == "index" else page / "index.html")
        assert html.is_file(), f"docs/{page}.md built no {html.relative_to(site)}"


def test_every_readme_link_resolves(site):
    """A relative link of the README names a file of the repository; one into docs/ with ``#anchor`` names a heading
    of that page (as the built site's ids)."""
    links = LINK.findall((ROOT / "README.md").read_text())
    assert any(link.startswith("docs/") for link in links), "the README links no docs page"
    for link in links:
        parts = urlsplit(link)
        if parts.scheme or link.startswith("#"):
            continue
        target = ROOT / unquote(parts.path)
        assert target.exists(), f"README links {link!r}: no {target.relative_to(ROOT)}"
        if parts.fragment:
            assert target.suffix == ".md" and target.is_relative_to(DOCS), f"README links {link!r}: anchor off docs/"
            page = target.relative_to(DOCS).with_suffix("")
            html = site / ("index.html" if page.name == "index" else page / "index.html")
            assert f'id="{parts.fragment}"' in html.read_text(), f"README links {link!r}: no such heading"
