site_name: bakery
site_description: An open normal-map baker - the manual
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - tables
  - admonition
  - attr_list
  - toc:
      permalink: true
  - mkdocs-click
validation:
  links:
    not_found: warn
    absolute_links: info
    unrecognized_links: warn
nav:
  - Home: index.md
  - "Usage": usage.md
  - "Batches": batches.md
  - "Conventions": conventions.md
  - "Accuracy": accuracy.md
  - "The speed/accuracy trade": trade.md
  - "Speed and memory": speed.md
  - "Extremes": extremes.md
  - "Preview": preview.md
  - "Map tools": map-tools.md
  - "Making the low": making-the-low.md
  - "The texturing map set": texturing-maps.md
  - "Light maps": light-maps.md
  - "Scene light maps": scene-light-maps.md
  - "Hard-surface assets": hard-surface.md
  - "FBX and the review page": fbx-and-review.md
  - "Dependencies": dependencies.md
  - "Layout": layout.md
  - Command reference: cli.md
