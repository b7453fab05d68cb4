"""A canonical Huffman code over a small alphabet, and its binary decoding tree.

The code is given by one length per symbol (:attr:`PrefixCode.lengths`): codes are handed
out in order of (length, symbol index), each the previous one plus one, shifted left when
the length grows (the canonical assignment of DEFLATE, RFC 1951 3.2.2). A symbol of
length 0 does not occur. One symbol alone has length 0: it costs no bits at all.

The tree is what the players walk, one bit at a time, most significant bit of each byte
first: node ``n`` has two references, for bit 0 and bit 1; a reference below
:data:`LEAF` is the next node, ``LEAF | s`` is symbol ``s``. :attr:`PrefixCode.root` is the
reference the walk starts from (a leaf when one symbol has length 0).
"""

from __future__ import annotations

import heapq
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["PrefixCode", "huffman_lengths", "prefix_code", "LEAF", "MAX_LENGTH"]

#: A tree reference at or above this is a leaf (``LEAF | symbol``).
LEAF = 0x80
#: The longest code (bits) the players' decoders are sized for.
MAX_LENGTH = 15


def huffman_lengths(counts: Sequence[int], max_length: int = MAX_LENGTH) -> tuple[int, ...]:
    """Huffman code lengths for ``counts`` (0 for a symbol of count 0), at most ``max_length``.

    Ties are broken by symbol index, so the same counts give the same lengths. Where the
    optimal code is longer than ``max_length``, the counts are halved (kept at least 1 for
    symbols that occur) until it is not: still a prefix code, a little longer on average.
    """
    used = [i for i, c in enumerate(counts) if c > 0]
    if not used:
        return tuple(0 for _ in counts)
    if len(used) == 1:
        return tuple(0 for _ in counts)
    weights = [int(counts[i]) for i in used]
    while True:
        lengths = _lengths(weights)
        if max(lengths) <= max_length:
            break
        weights = [max(1, w // 2) for w in weights]
    out = [0] * len(counts)
    for i, n in zip(used, lengths, strict=True):
        out[i] = n
    return tuple(out)


def _lengths(weights: list[int]) -> list[int]:
    """Huffman lengths of ``weights`` (at least two), ties by first index."""
    heap: list[tuple[int, int, list[int]]] = [(w, i, [i]) for i, w in enumerate(weights)]
    heapq.heapify(heap)
    depth = [0] * len(weights)
    order = len(weights)
    while len(heap) > 1:
        w1, _, a = heapq.heappop(heap)
        w2, _, b = heapq.heappop(heap)
        for i in a + b:
            depth[i] += 1
        heapq.heappush(heap, (w1 + w2, order, a + b))
        order += 1
    return depth


@dataclass(frozen=True)
class PrefixCode:
    """A canonical prefix code: one length per symbol, codes by (length, index).

    Attributes:
        lengths: bits of each symbol's code (0: the symbol does not occur, or is alone).
        codes: each symbol's code as an integer of ``lengths[s]`` bits (0 for length 0).
        nodes: the decoding tree, (reference for bit 0, reference for bit 1) per node.
        root: the reference a walk starts from.
    """

    lengths: tuple[int, ...]
    codes: tuple[int, ...]
    nodes: tuple[tuple[int, int], ...]
    root: int

    @property
    def longest(self) -> int:
        """The longest code [bits]."""
        return max(self.lengths, default=0)


def prefix_code(lengths: Sequence[int]) -> PrefixCode:
    """The canonical code and tree of ``lengths`` (a complete prefix code, or one symbol).

    Raises:
        ValueError: the lengths are not a complete prefix code (Kraft sum 1), more than
            127 symbols, or longer than :data:`MAX_LENGTH`.
    """
    lengths = tuple(int(n) for n in lengths)
    if len(lengths) > LEAF - 1 or any(not 0 <= n <= MAX_LENGTH for n in lengths):
        raise ValueError(f"code lengths 0..{MAX_LENGTH} for at most {LEAF - 1} symbols")
    used = [s for s, n in enumerate(lengths) if n > 0]
    if not used:
        if len(lengths) != 1:
            raise ValueError("one symbol without a code, or codes for two or more")
        return PrefixCode(lengths, (0,), (), LEAF | 0)
    if sum(2.0 ** -lengths[s] for s in used) != 1.0:
        raise ValueError("code lengths that make a complete prefix code (Kraft sum 1)")
    codes = [0] * len(lengths)
    code, prev = 0, 0
    for s in sorted(used, key=lambda s: (lengths[s], s)):
        code <<= lengths[s] - prev
        codes[s], prev = code, lengths[s]
        code += 1
    nodes: list[list[int]] = [[-1, -1]]
    for s in used:
        node = 0
        for k in range(lengths[s] - 1, -1, -1):
            bit = (codes[s] >> k) & 1
            if k == 0:
                nodes[node][bit] = LEAF | s
            else:
                if nodes[node][bit] < 0:
                    nodes.append([-1, -1])
                    nodes[node][bit] = len(nodes) - 1
                node = nodes[node][bit]
    return PrefixCode(lengths, tuple(codes), tuple((a, b) for a, b in nodes), 0)
