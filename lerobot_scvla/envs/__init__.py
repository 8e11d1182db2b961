"""The ``sapien_articulated`` env for ``lerobot-eval``: one step = one attempt at pulling a part open."""
