"""Python warnings shown as one-line notes: ``nseca CMD: note: …`` on stderr.

A warning on valid input (an old model file's values, a fallback taken) is information for
the user, not a Python diagnostic: no source path, no line of code, one line each.
"""

from __future__ import annotations

import sys
import warnings


def show_warnings_as_notes(command: str) -> None:
    """Route every warning of this process to one ``nseca COMMAND: note: …`` line."""

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        text = " ".join(str(message).split())
        print(f"nseca {command}: note: {text}", file=sys.stderr)

    warnings.showwarning = show
    warnings.simplefilter("default")
