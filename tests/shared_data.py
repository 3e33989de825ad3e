"""Where the tests find the OpenSim reference data: ``tests/data/opensim`` in this repository."""

from pathlib import Path

#: OpenSim's arm26 model and reference results (unmodified; see its NOTICE.md).
OPENSIM_DATA = Path(__file__).resolve().parent / "data" / "opensim"
#: The arm26 model file.
ARM26 = OPENSIM_DATA / "arm26.osim"
