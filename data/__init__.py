"""Bundled default dataset for inkgraph (see PROVENANCE.md)."""
