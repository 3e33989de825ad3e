"""nseca.identify layer (see DESIGN.md)."""
