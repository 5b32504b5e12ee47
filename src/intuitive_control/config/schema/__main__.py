"""``python -m intuitive_control.config.schema``: print the reference tables of
``docs/scenarios.md``."""

from .markdown import schema_markdown

print(schema_markdown())
