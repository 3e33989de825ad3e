"""nseca.actuator layer (see DESIGN.md)."""
