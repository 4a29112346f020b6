"""flexiclip.export.lottie: ``animation.json`` (:mod:`.document`, ``write_lottie``), from Lottie
paths (:mod:`.paths`), paint (:mod:`.paint`) and clip-path masks / mask mattes (:mod:`.clip`)."""
