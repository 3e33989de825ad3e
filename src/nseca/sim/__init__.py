"""nseca.sim layer (see DESIGN.md)."""
