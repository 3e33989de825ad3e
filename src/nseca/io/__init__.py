"""File formats: OpenSim ``.sto``/``.mot``, run logs, design and hardware-profile files."""
