"""bakery: bake tangent-space normal and height maps from a high mesh onto a low mesh."""

__version__ = "0.1.0"
