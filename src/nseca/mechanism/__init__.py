"""nseca.mechanism layer (see DESIGN.md)."""
