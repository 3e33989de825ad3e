"""nseca.design layer (see DESIGN.md)."""
