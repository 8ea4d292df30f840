"""Figures, HTML and PDF reports built from stage artifacts."""

__all__: list[str] = []
