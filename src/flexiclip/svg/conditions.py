"""SVG conditional processing (``systemLanguage``, ``requiredExtensions``), decided as resvg decides it.

The clipart is drawn for an English reader (resvg's default language list,
:data:`LANGUAGES`, which :mod:`flexiclip.svg.resvg_render` passes to resvg too,
so the shapes and the textures choose the same ``<switch>`` child):

* ``systemLanguage="ru, en-GB"`` holds when one of its languages, or its primary
  subtag (``en`` of ``en-GB``), is in :data:`LANGUAGES`;
* ``requiredExtensions`` never holds (no extension is supported);
* ``requiredFeatures`` always holds (SVG 2 dropped it).

A drawn element whose conditions fail is not drawn; a ``<switch>`` draws its
first element child whose conditions hold.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

#: Languages of the reader, as resvg's ``Options::languages`` (default ``["en"]``).
LANGUAGES: tuple[str, ...] = ("en",)


def conditions_pass(el: ET.Element, languages: tuple[str, ...] = LANGUAGES) -> bool:
    """Whether ``el``'s conditional processing attributes hold for ``languages``."""
    if el.get("requiredExtensions") is not None:
        return False
    text = el.get("systemLanguage")
    if text is None:
        return True
    wanted = {lang.strip().lower() for lang in languages}
    for lang in text.split(","):
        lang = lang.strip().lower()
        if lang and (lang in wanted or lang.split("-", 1)[0] in wanted):
            return True
    return False
