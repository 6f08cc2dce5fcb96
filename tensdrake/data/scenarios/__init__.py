"""Scenario presets (YAML) that a user copies and edits: see tensdrake.diagrams.station."""
