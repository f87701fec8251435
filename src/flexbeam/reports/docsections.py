"""Sections of a doc rendered from data: the text between ``begin(name)`` and ``end(name)`` markers.

Shared by the report scripts (stability_report, control_report, sweeps_report) that render a doc's
numbers from the data they measured, and by their doc == data tests.
"""

from __future__ import annotations


def read(text: str, names, begin, end, doc: str) -> dict[str, str]:
    """name -> text between its markers (ValueError naming the first missing marker)."""
    out = {}
    for name in names:
        b, e = begin(name), end(name)
        if b not in text or e not in text:
            raise ValueError(f"{doc} lacks the markers {b!r} … {e!r}")
        i, j = text.index(b) + len(b), text.index(e)
        out[name] = text[i:j].strip("\n") + "\n"
    return out


def replace(text: str, sections: dict[str, str], begin, end) -> str:
    """text with each named section replaced by its rendered text."""
    for name, md in sections.items():
        b, e = begin(name), end(name)
        i, j = text.index(b) + len(b), text.index(e)
        text = text[:i] + "\n" + md + text[j:]
    return text
