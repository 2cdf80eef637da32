# The documentation site: `pip install -e ".[docs]"`, then `mkdocs build --strict` (CI builds
# it into out/site) or `mkdocs serve`. The pages are docs/*.md; the API reference is made
# from the docstrings by mkdocstrings.
site_name: towelsim
site_description: >-
  MuJoCo benchmark and Gymnasium environment for picking towels from a pile
  (reproduces Wang et al., Sensors 2019)
docs_dir: docs
# the build's own helpers (a MkDocs hook and a Griffe extension), not pages
exclude_docs: |
  /_ext/
theme:
  name: readthedocs
  navigation_depth: 3
nav:
  - Home: index.md
  - Architecture: architecture.md
  - Scenes and towels: scenes-and-towels.md
  - The simulated D435: d435.md
  - The robot and GN: robot-and-grasp-models.md
  - Physics presets: physics-presets.md
  - Planners: planners.md
  - Gymnasium environments: environments.md
  - Reproducing the paper: reproducing-the-paper.md
  - Benchmarks and studies: experiments.md
  - The command line: command-line.md
  - Extending towelsim: extending.md
  - Install and dependencies: dependencies.md
  - API reference: api.md
# every link checked: a broken link, a missing page or a missing anchor fails --strict
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
markdown_extensions:
  - toc:
      permalink: true
  - admonition
hooks:
  # the repository files the pages link to (../BENCHMARKS.md, ../experiments/results/...)
  - docs/_ext/repo_files.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          # towelsim/ from the checkout; towelsim.planners (planners/) and towelsim.envs
          # (envs/), which pyproject's package-dir maps into the package, by the extension
          paths: [.]
          options:
            docstring_style: google
            docstring_options:
              # many parameters are typed in neither the signature nor the docstring
              warn_missing_types: false
            extensions:
              - docs/_ext/griffe_package_dir.py:PackageDir
              - docs/_ext/griffe_package_dir.py:SphinxRoles
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 3
            members_order: source
            show_if_no_docstring: false
            filters: ["!^_"]
            merge_init_into_class: true
            show_signature_annotations: true
