# The documentation site: `mkdocs build --strict` (tests/test_docs.py runs it), `mkdocs serve`.
site_name: gpsnav
site_description: MAVLink companion-computer GPS navigator (the SUST JECS 2015 guidance law)
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
# every link must resolve and every page be in the navigation: a warning fails --strict
validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
hooks:
  - tools/docs_reference.py  # a stale docs/reference/command-line.md fails the build
exclude_docs: |
  quality.json
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            show_source: false
            show_root_heading: true
            heading_level: 3
            members_order: source
            docstring_style: sphinx
            show_if_no_docstring: false
            filters: ["!^_"]
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - With ArduPilot:
      - Rover, boat, Plane, SITL: ardupilot.md
      - Speed in m/s: speed.md
  - With PX4: px4.md
  - Without an autopilot:
      - Wiring, firmware, gpsd: without-autopilot.md
      - On a Raspberry Pi: raspberry-pi.md
  - Missions:
      - Missions and files: missions.md
      - The vehicle's mission: mission-from-vehicle.md
  - Safety:
      - Safety and failsafes: safety.md
      - A safe end, the GCS failsafe: safe-end.md
      - What the ground station sees: ground-station.md
  - The two laws: laws.md
  - The fake vehicle and gpsnav sim: fake-vehicle.md
  - Reference:
      - Command line and configuration: reference/command-line.md
      - API of the pure modules: reference/api.md
      - Specification: SPEC.md
  - Benchmarks and quality:
      - Overview: performance.md
      - Benchmarks: benchmarks.md
      - Navigation quality: quality.md
  - Development: development.md
