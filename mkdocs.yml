site_name: qposc
site_description: QP-based whole-body operational-space control with ProxSuite, validated in MuJoCo
repo_url: https://example.invalid/qposc
repo_name: qposc
strict: true
exclude_docs: |
  *.py
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.arithmatex:
      generic: true
hooks:
  - docs/hooks.py
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            extensions:
              - docs/griffe_roles.py:SphinxRoles
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            merge_init_into_class: true
            show_if_no_docstring: false
            filters: ["!^_"]
            heading_level: 2
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Sign conventions: conventions.md
  - Robots and scenes: robots.md
  - Bringing your own robot: own-robot.md
  - Tasks:
      - tasks/index.md
      - Frame tasks: tasks/frame.md
      - Posture: tasks/posture.md
      - CoM and momentum: tasks/com-momentum.md
      - Limits: tasks/limits.md
      - Contacts: tasks/contacts.md
      - Force control: tasks/force.md
      - Hybrid position/force: tasks/hybrid.md
      - Impedance and stiffness: tasks/impedance.md
      - Collision avoidance: tasks/collision.md
      - Strict priorities: tasks/priorities.md
      - Your own task: tasks/custom.md
  - Walking: walking.md
  - The compiled tick: compiled-tick.md
  - Safety and failure behaviour: safety.md
  - When the model is wrong: model-errors.md
  - Validation scenarios: validation.md
  - Robustness sweeps: sweeps.md
  - Benchmarks: benchmarks.md
  - API reference:
      - osc: api/osc.md
      - tasks: api/tasks.md
      - robots: api/robots.md
      - osc.validation: api/validation.md
