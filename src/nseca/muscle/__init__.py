"""nseca.muscle layer (see DESIGN.md)."""
