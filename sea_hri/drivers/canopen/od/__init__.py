"""The shipped object dictionary of the SEA drive (``sea_drive.eds``) and its builder (:mod:`.build_eds`)."""

from pathlib import Path

#: The shipped EDS file of the emulated SEA drive (the one place that names it).
EDS_PATH = Path(__file__).with_name("sea_drive.eds")
