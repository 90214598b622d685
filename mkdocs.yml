site_name: vbipem
site_description: >-
  Random vibration of train–track–bridge systems under travelling seismic waves and track
  irregularities, by the pseudo-excitation method, checked against Monte Carlo.
docs_dir: docs
site_dir: site
strict: true

# the build hooks live beside the pages but are not pages
exclude_docs: |
  hooks/

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - navigation.footer
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      toggle:
        icon: material/brightness-7
        name: dark mode
    - scheme: slate
      toggle:
        icon: material/brightness-4
        name: light mode

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Tutorial: tutorial.ipynb
  - Case keys: case-keys.md
  - Result files: result-files.md
  - Specifying the earthquake: earthquake.md
  - Recorded accelerograms: records.md
  - Any bridge: bridges.md
  - Your own bridge model: imported.md
  - Long viaducts: long-viaducts.md
  - Conventions: conventions.md
  - Decisions: decisions.md
  - Validation: validation.md
  - Performance: performance.md
  - Results: results.md
  - Checks and safety maps: checks.md
  - API reference:
      - api/index.md
      - vbipem: api/vbipem.md
      - vbipem.config: api/config.md
      - vbipem.excitation: api/excitation.md
      - vbipem.response: api/response.md
      - vbipem.studies: api/studies.md
      - vbipem.io: api/io.md
      - vbipem.plots: api/plots.md
      - vbipem.drawing: api/drawing.md
      - vbipem.compare: api/compare.md

hooks:
  - docs/hooks/generated.py

extra_css:
  - stylesheets/extra.css

# equations in docstrings ($…$, $$…$$): MathJax, loaded by the reader's browser
extra_javascript:
  - javascripts/mathjax.js
  - https://unpkg.com/mathjax@3/es5/tex-mml-chtml.js

validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

markdown_extensions:
  - toc:
      permalink: true
  - admonition
  - attr_list
  - tables
  - footnotes
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight:
      anchor_linenums: true
  - pymdownx.inlinehilite
  - pymdownx.arithmatex:
      generic: true

plugins:
  - search
  - autorefs
  - mkdocs-jupyter:
      include: ["tutorial.ipynb"]
      # VBIPEM_DOCS_EXECUTE=false skips running the tutorial (a quick preview of the pages)
      execute: !ENV [VBIPEM_DOCS_EXECUTE, true]
      allow_errors: false
      include_source: true
      # the nav says "Tutorial"; the notebook's own title stays on the page
      ignore_h1_titles: true
      kernel_name: python3
      # always execute against the installed code: a cached page could hide a change
      cache: false
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            # Sphinx roles and math of the docstrings as Markdown (docs/hooks/griffe_rst.py)
            extensions:
              - docs/hooks/griffe_rst.py
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_symbol_type_heading: true
            show_symbol_type_toc: true
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: true
            signature_crossrefs: true
            heading_level: 2
