"""Bad input of the analysis tools: one line "epd analyze: ..." and exit status 1."""

import sys


class AnalyzeError(Exception):
    """Bad input: reported as one line "epd analyze: ..." and exit status 1."""


def warn(msg: str) -> None:
    print(f"epd analyze: warning: {msg}", file=sys.stderr)
