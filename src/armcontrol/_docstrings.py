"""The Parameters section of a NumPy-style docstring, read as data (for ``armcontrol describe``).

One source: what a parameter means, its type and its unit are written once, in the docstring
of the callable, and its default once, in the signature. A unit is written at the end of the
type line in square brackets::

    kp : float or (n,) array, > 0 [1/s²]
        Proportional gain of the error dynamics.

An entry whose description is ``Passed to :class:`Name`.`` is read from the docstring of
``Name`` (looked up in the module of the documented object), so a forwarded option is also
documented once.
"""

from __future__ import annotations

import inspect
import re
import sys
from dataclasses import dataclass
from typing import Any

_HEADER = re.compile(r"^(?P<names>\*{0,2}\w+(?:\s*,\s*\*{0,2}\w+)*)\s*(?::\s*(?P<type>.*))?$")
_UNIT = re.compile(r"^(?P<type>.*?)\s+\[(?P<unit>[^\[\]]+)\]$|^\[(?P<only>[^\[\]]+)\]$")
_PASSED = re.compile(r"^Passed to :class:`~?(?P<target>[\w.]+)`")
_SECTION_RULE = re.compile(r"^-{3,}$")


@dataclass(frozen=True)
class ParameterDoc:
    """One entry of a Parameters section.

    Attributes
    ----------
    name : str
    type : str -- the type line without its unit (e.g. ``"float or (n,) array, > 0"``).
    unit : str -- the unit from the type line's ``[...]``, or ``""`` if none is written.
    description : str -- the entry's text, paragraphs separated by a blank line.
    """

    name: str
    type: str
    unit: str
    description: str


@dataclass(frozen=True)
class ParameterInfo:
    """A constructor parameter: its signature (name, default) and its documentation.

    Attributes
    ----------
    name : str
    default : object -- the default value, or :data:`inspect.Parameter.empty` if required.
    doc : ParameterDoc or None -- None if the docstring does not document it.
    """

    name: str
    default: Any
    doc: ParameterDoc | None

    @property
    def required(self) -> bool:
        """Whether the parameter has no default."""
        return self.default is inspect.Parameter.empty


def _section(doc: str, title: str) -> list[str]:
    """The lines of section ``title`` of a cleaned docstring (without its heading)."""
    lines = doc.splitlines()
    for i in range(len(lines) - 1):
        if lines[i].strip() == title and _SECTION_RULE.match(lines[i + 1].strip()):
            body: list[str] = []
            for j in range(i + 2, len(lines)):
                nxt = lines[j + 1].strip() if j + 1 < len(lines) else ""
                if lines[j].strip() and _SECTION_RULE.match(nxt):
                    break  # the next section's heading
                body.append(lines[j])
            return body
    return []


def parse_parameters(doc: str) -> dict[str, ParameterDoc]:
    """The entries of the Parameters section of the docstring ``doc``, by parameter name.

    An entry ``a, b : type`` documents both names. The section ends at the next section, or at
    the first unindented line that is not an entry (a paragraph after the list).
    """
    doc = inspect.cleandoc(doc)
    out: dict[str, ParameterDoc] = {}
    names: list[str] = []
    type_text = unit = ""
    text: list[str] = []

    def flush() -> None:
        description = "\n\n".join(
            " ".join(part.split()) for part in "\n".join(text).strip().split("\n\n") if part
        )
        for name in names:
            out[name] = ParameterDoc(name, type_text, unit, description)

    for line in _section(doc, "Parameters"):
        if line and not line[0].isspace():
            match = _HEADER.match(line.strip())
            if match is None:
                break  # a paragraph after the list of parameters
            flush()
            names = [n.strip().lstrip("*") for n in match["names"].split(",")]
            type_text, unit = (match["type"] or "").strip(), ""
            unit_match = _UNIT.match(type_text)
            if unit_match is not None:
                unit = (unit_match["unit"] or unit_match["only"]).strip()
                type_text = (unit_match["type"] or "").strip()
            text = []
        else:
            text.append(line.strip())
    flush()
    return out


def documented_parameters(obj: Any) -> dict[str, ParameterDoc]:
    """The Parameters section of ``obj``'s docstring (a class: its own and its ``__init__``'s),
    with forwarded entries (``Passed to :class:`Name`.``) read from ``Name``'s docstring."""
    doc = inspect.getdoc(obj) or ""
    if inspect.isclass(obj):
        doc += "\n\n" + (inspect.getdoc(obj.__init__) or "")
    entries = parse_parameters(doc)
    module = sys.modules.get(getattr(obj, "__module__", ""), None)
    for name, entry in entries.items():
        match = _PASSED.match(entry.description)
        target = getattr(module, match["target"].rsplit(".", 1)[-1], None) if match else None
        if target is not None and target is not obj:
            forwarded = documented_parameters(target).get(name)
            if forwarded is not None:
                entries[name] = forwarded
    return entries


def constructor_parameters(cls: type, skip: tuple[str, ...] = ("self",)) -> list[ParameterInfo]:
    """Every parameter of ``cls``'s constructor but those in ``skip``, in signature order, with
    its default and its documentation."""
    docs = documented_parameters(cls)
    out = []
    for name, param in inspect.signature(cls.__init__).parameters.items():  # type: ignore[misc]
        if name in skip or param.kind in (param.VAR_POSITIONAL, param.VAR_KEYWORD):
            continue
        out.append(ParameterInfo(name, param.default, docs.get(name)))
    return out
