"""flexiclip.export.svg: vector frames (:mod:`.frames`), the animated SVG (:mod:`.animated`) and
the paint they keep from the source document (:mod:`.paint`)."""
