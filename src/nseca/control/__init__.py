"""nseca.control layer (see DESIGN.md)."""
