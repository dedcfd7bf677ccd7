"""Example coloc-fg plug-ins (see pyproject.toml for their entry points)."""
