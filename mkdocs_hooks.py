"""MkDocs hooks (mkdocs.yml ``hooks:``): the site's "Laws" section is built, not listed.

Its pages are docs/laws/*.md, the registered laws' pages first in the order of
:data:`mac.laws.REGISTRY` (a page shared by several laws once), then any other page of the
folder by name, each titled by its first heading; so a new law's page needs no line in
mkdocs.yml (docs/architecture.md, "Adding a law").
"""
from __future__ import annotations

from pathlib import Path


def on_config(config):
    """Fill the nav's ``Laws`` entry (mkdocs.yml writes it as an empty list)."""
    from mac.laws import REGISTRY  # the registry alone: light (no NumPy, no CasADi)

    folder = Path(config["docs_dir"]) / "laws"
    pages = [f"laws/{name}.md" for name in dict.fromkeys(law.name for law in REGISTRY)
             if (folder / f"{name}.md").is_file()]
    pages += sorted(f"laws/{p.name}" for p in folder.glob("*.md") if f"laws/{p.name}" not in pages)
    for entry in config["nav"]:
        if isinstance(entry, dict) and "Laws" in entry:
            entry["Laws"] = pages
    return config
