"""nseca.report layer (see docs/architecture.md, "nseca.report")."""
