"""The scenario: the typed schema, reading and writing its YAML, overrides and variants, and the
generated reference; data only (no pydrake.systems)."""
