# The documentation site: `pip install -e ".[docs]" && mkdocs build --strict` (CI: .ci/run), or `mkdocs serve`.
# No `nav:` on purpose: every page in docs/ appears by itself (MkDocs lists them by file name), and the
# API reference pages are generated for every public module by docs/api/gen_pages.py.
site_name: kinchain
site_description: Robot kinematics for Python and the shell
repo_url: ""
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy
exclude_docs: |
  *.py
validation:
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
plugins:
  - search
  - gen-files:
      scripts:
        - docs/api/gen_pages.py
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: false
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            heading_level: 2
