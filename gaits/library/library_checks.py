"""Checks of a whole motion library that no single key's validation can make.

- names that generated C would merge (``walk-fast`` and ``walk_fast``, or the transitions
  ``a->b_to_c`` and ``a_to_b->c``) are refused at the move's line;
- a sequence whose walking move follows another with no transition pair (and no
  ``through_standing``) is refused at the step's line, before anything is planned;
- ``commands``: a move or pose each, one printable character each, each once.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

from gaits.infra.errors import SpecError
from gaits.infra.fields import c_name
from gaits.infra.yaml_source import YamlDocument
from gaits.spec import GaitSpec

if TYPE_CHECKING:
    from gaits.library.library_file import PoseSpec, SequenceEntry

__all__ = ["require_distinct_c_names", "require_transitions", "require_commands"]


def _segment_sources(moves: Mapping[str, GaitSpec], poses: Mapping[str, PoseSpec],
                     pairs: tuple[tuple[str, str], ...]) -> list[tuple[str, str]]:
    """(segment name, the move or pose whose key it comes from) of every segment planned."""
    out = [(f"{kind}:{m}", m) for m in moves for kind in ("start", "loop", "stop")]
    out += [(name, m) for m in moves for name in (f"stand->{m}.standing", f"{m}.standing->stand")]
    for p in poses:
        out.append((f"hold:{p}", p))
        if p == "rest":
            out += [("sit_down", p), ("stand_up", p)]
        elif p != "stand":
            out += [(f"stand->{p}", p), (f"{p}->stand", p)]
    return out + [(f"{a}->{b}", b) for a, b in pairs]


def require_distinct_c_names(doc: YamlDocument, moves: Mapping[str, GaitSpec],
                              poses: Mapping[str, PoseSpec],
                              pairs: tuple[tuple[str, str], ...]) -> None:
    """Refuse names that generated C would merge into one macro (``walk-fast``, ``walk_fast``)."""
    def key(name: str) -> tuple[str, ...]:
        return (name,) if name in ("stand", "rest") else ("moves", name)

    for what, items in (("move", [(n, n) for n in [*poses, *moves]]),
                        ("segment", _segment_sources(moves, poses, pairs))):
        seen: dict[str, str] = {}
        for name, source in items:
            other = seen.setdefault(c_name(name), name)
            if other != name:
                raise SpecError(doc.locate(key(source)), ".".join(key(source)), source,
                                f"a name whose {what} {name!r} stays apart from {other!r} in "
                                f"generated C (both would be {c_name(name)}): names that "
                                "differ in more than '-', '_', '.', '->' and case",
                                problem="two names become one C name")


def require_transitions(doc: YamlDocument, name: str, entries: tuple[SequenceEntry, ...],
                         moves: Mapping[str, GaitSpec], pairs: set[tuple[str, str]],
                         through_standing: bool) -> None:
    """Refuse a walking move that follows another in a sequence with no transition.

    A pair in ``transitions.pairs`` (or ``through_standing``) is needed: refused here,
    before anything is planned.
    """
    at = "stand"
    for i, entry in enumerate(entries):
        if at in moves and entry.move in moves and at != entry.move \
                and (at, entry.move) not in pairs and not through_standing:
            key = ("sequences", name, i, "move")
            raise SpecError(doc.locate(key), ".".join(map(str, key)), entry.move,
                            f"a move with a transition from {at} (transitions.pairs lists no "
                            f"[{at}, {entry.move}]): add the pair, or set "
                            "transitions.through_standing: true",
                            problem=f"no transition {at} -> {entry.move}")
        at = entry.move


def require_commands(doc: YamlDocument, commands: Mapping[str, str], moves: Mapping[str, GaitSpec],
              poses: Mapping[str, PoseSpec]) -> dict[str, str]:
    """The ``commands`` a library chooses: a move or pose each, printable, each once.

    ``q`` is ``play``'s quit key and space is ``stand``'s: neither is any other goal's.
    """
    seen: dict[str, str] = {}
    for name, char in commands.items():
        key = ("commands", name)
        if name not in moves and name not in poses:
            raise SpecError(doc.locate(key), f"commands.{name}", name,
                            f"a move or pose of the library ({', '.join([*poses, *moves])})",
                            problem=f"unknown move {name!r}")
        reserved = (char == "q" or (char == " " and name != "stand"))
        if not " " <= char <= "~" or char in seen or reserved:
            also = f", not {seen[char]}'s too" if char in seen else \
                (" (q quits play, space is stand's)" if reserved else "")
            raise SpecError(doc.locate(key), f"commands.{name}", char,
                            f"one printable ASCII character of its own{also}")
        seen[char] = name
    return dict(commands)
