"""Scenario presets (YAML) that a user copies and edits: see diagrams.station."""
