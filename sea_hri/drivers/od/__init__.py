"""The shipped object dictionary of the SEA drive (``sea_drive.eds``) and its builder (:mod:`.build_eds`)."""
