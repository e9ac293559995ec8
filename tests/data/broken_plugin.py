"""Test plugin that fails at import."""

raise RuntimeError("boom")
