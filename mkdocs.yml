# The docs site: `pip install -e ".[docs]"`, then `mkdocs build --strict` (writes site/, gitignored;
# warnings are errors; offline: no CDN fonts, the notebooks run on this machine's kernel).
# The home page is README.md; the API reference pages are generated from towfmu.__all__; any
# docs/*.md page and docs/notebooks/*.ipynb notebook missing from `nav` is appended to it
# (docs/_site/hooks.py), so a new page never breaks the build. tests/test_docs_site.py builds it.
site_name: towfmu
site_description: Directional stability of two ships in close-proximity towing, as FMI 2.0 co-simulation FMUs
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  font: false          # no Google Fonts: the build and the pages work offline
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.suggest

hooks:
  - docs/_site/hooks.py

# docs/ also holds the generator of its numbers and their data: not pages
exclude_docs: |
  _site/
  scripts/
  *.py
  *.json

validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    absolute_links: warn
    unrecognized_links: warn
    anchors: warn

markdown_extensions:
  - tables
  - admonition
  - attr_list
  - md_in_html
  - toc:
      permalink: true
      slugify: !!python/object/apply:pymdownx.slugs.slugify {kwds: {case: lower}}   # GitHub's anchors
  - pymdownx.superfences
  - pymdownx.details
  - mdx_truly_sane_lists:   # nested lists indented by 2 (or 3) as on GitHub, not Python-Markdown's 4
      nested_indent: 2
      truly_sane: true

plugins:
  - search
  - mkdocs-jupyter:
      include: ["notebooks/*.ipynb"]
      execute: true
      allow_errors: false   # an error in a notebook fails the build
      cache: false          # always run against this checkout's code
      include_requirejs: false
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            extensions:
              - docs/_site/griffe_roles.py:SphinxRoles   # Sphinx roles -> links or code
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            show_symbol_type_heading: true
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: true
            merge_init_into_class: true
            inherited_members: true   # the results' shared methods (units, to_pandas, plot, ...)
            members_order: source
            filters: ["!^_"]
            heading_level: 2

nav:
  - Home: index.md
  - User guide:
      - User guide: user-guide.md
      - Installing: installing.md
      - Real units: real-units.md
      - Margins and sensitivities: margins.md
      - Uncertainty: uncertainty.md
      - Autopilot design: autopilot-design.md
      - When a run stops: faults.md
  - Examples:
      - "The thesis' unstable pair": notebooks/unstable_pair.ipynb
      - "A tug and barge in SI": notebooks/si_tow.ipynb
  - Theory and validation:
      - Theory and methods: theory.md
      - Validation: validation.md
  - FMUs and hosts:
      - Interoperability: interoperability.md
      - FMU behaviour: fmu-behaviour.md
      - Non-Python hosts: performance-hosts.md
  - Speed:
      - Benchmarks: benchmarks.md
      - Benchmark figures: benchmarks-data.md
      - The master's speed: master-speed.md
  - API reference: reference/index.md   # expanded to the generated pages (docs/_site/hooks.py)
  - Development: development.md
