"""The main job (``scvla-demo``): an ordered list of stages, each a small module with its own sized config."""
