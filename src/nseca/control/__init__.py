"""nseca.control layer (see docs/architecture.md, "nseca.control")."""
