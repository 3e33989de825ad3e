"""nseca.report layer (see DESIGN.md)."""
