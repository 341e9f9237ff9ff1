# The documentation site: python -m mkdocs build --strict (tests/test_docs_site.py); the
# `docs` extra installs what it needs.
site_name: mac — the multi-arm controller compiler
site_description: A compiler from robot-arm descriptions to nonlinear-feedback controllers in C (Tarn, Bejczy and Yun)
docs_dir: docs
site_dir: site
theme:
  name: readthedocs
  navigation_depth: 3
strict: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
markdown_extensions:
  - tables
  - fenced_code
  - toc:
      permalink: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            heading_level: 3
            members_order: source
hooks:
  - mkdocs_hooks.py
nav:
  - Home: index.md
  - Install: install.md
  - The system file: system-file.md
  - The command line: cli.md
  - Laws: []  # filled by mkdocs_hooks.py: docs/laws/*.md in the law registry's order
  - The C API: c-api.md
  - The Python API: python.md
  - API reference: api.md
  - Firmware: firmware.md
  - Verification: verification.md
  - Robustness campaigns: campaigns.md
  - Robustness of every law: robustness.md
  - Architecture: architecture.md
  - Sources: sources.md
