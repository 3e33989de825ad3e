"""Where the tests find the OpenSim reference data (../shared/data/opensim, beside the repo)."""

from pathlib import Path

#: OpenSim's arm26 model and reference results (read-only; see its NOTICE.md).
OPENSIM_DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "opensim"
#: The arm26 model file.
ARM26 = OPENSIM_DATA / "arm26.osim"
