"""nseca.identify layer (see docs/architecture.md, "nseca.identify")."""
