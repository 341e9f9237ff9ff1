"""The documentation site (mkdocs.yml, docs/) builds with warnings as errors -- broken links
and anchors, pages missing from the nav, docstrings the API page cannot render -- and every
page of docs/ becomes a page of the site."""
from __future__ import annotations

import subprocess
import sys

from pathlib import Path

from conftest import ROOT


def test_the_site_builds_strict_with_every_page(tmp_path):
    site = tmp_path / "site"
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(site)],
                       cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-5000:]
    pages = sorted((ROOT / "docs").rglob("*.md"))
    assert len(pages) >= 20
    for page in pages:
        rel = page.relative_to(ROOT / "docs").with_suffix("")
        html = site / ("index.html" if rel == Path("index") else rel / "index.html")
        assert html.is_file(), f"{page.relative_to(ROOT)}: no {html.relative_to(site)} in the site"
    api = (site / "api" / "index.html").read_text()
    for name in ("mac.describe.load_system", "mac.model.build_model", "mac.compiler.compile",
                 "mac.build.Controller", "mac.harness.simulate.simulate", "mac.campaign.run_campaign"):
        assert f'id="{name}"' in api, f"the API page lacks {name}"
