"""The application: the ``sea-hri`` command (:mod:`.cli`, :mod:`.drive`), running a scenario
(:mod:`.run`), its summary (:mod:`.summary`) and figures (:mod:`.plots`)."""
