"""Uncertainty block structures in MATLAB's ``blk`` convention (``mussv``, Robust Control Toolbox).

Each row ``[r, c]`` of ``blk`` is one block of Delta = diag(Delta_1, ..., Delta_m):

- ``[r, 0]`` with r > 1: a repeated complex scalar, Delta_i = delta_i I_r;
- ``[1, 0]`` or ``[1, 1]``: a complex scalar;
- ``[r, c]``: a full complex r x c block.

Delta_i maps c_i signals to r_i, so the matrix M that Delta closes is (sum c) x (sum r):
block i owns rows ``row_slices[i]`` (c_i of them) and columns ``col_slices[i]`` (r_i).
Real (negative) blocks are not supported. D-scalings commuting with Delta are a positive
scalar per full or scalar block, and a Hermitian positive-definite r x r matrix per
repeated scalar block (Packard & Doyle 1993, sec. 6).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ilcbase.errors import ModelError

__all__ = ["Block", "BlockStructure", "block_structure"]


@dataclass(frozen=True)
class Block:
    """One uncertainty block.

    Attributes
    ----------
    rows, cols : int
        Delta_i is rows x cols (a repeated scalar block has rows == cols).
    repeated : bool
        True for delta I_r with r > 1; its D-scaling is an r x r matrix.
    """

    rows: int
    cols: int
    repeated: bool

    @property
    def matrix_scaling(self) -> bool:
        """True when the D-scaling of this block is a matrix (repeated scalar, r > 1)."""
        return self.repeated

    def to_blk(self) -> list[int]:
        """The block's row in MATLAB's convention."""
        return [self.rows, 0] if self.repeated else [self.rows, self.cols]


@dataclass(frozen=True)
class BlockStructure:
    """A validated block structure; see the module docstring for the convention.

    Attributes
    ----------
    blocks : tuple of Block
    """

    blocks: tuple[Block, ...]

    @property
    def shape(self) -> tuple[int, int]:
        """Shape (sum c, sum r) of the matrix M this structure closes."""
        return sum(b.cols for b in self.blocks), sum(b.rows for b in self.blocks)

    @property
    def row_slices(self) -> list[slice]:
        """Rows of M feeding each block (c_i each)."""
        return _slices([b.cols for b in self.blocks])

    @property
    def col_slices(self) -> list[slice]:
        """Columns of M fed by each block (r_i each)."""
        return _slices([b.rows for b in self.blocks])

    @property
    def n_repeated(self) -> int:
        """S: number of repeated scalar blocks (r > 1)."""
        return sum(b.repeated for b in self.blocks)

    @property
    def n_full(self) -> int:
        """F: number of full (and 1x1 scalar) blocks."""
        return len(self.blocks) - self.n_repeated

    @property
    def exact(self) -> bool:
        """True when the D-scaled upper bound equals mu for every M: 2 S + F <= 3.

        Packard & Doyle (1993), "The complex structured singular value", sec. 9.
        """
        return 2 * self.n_repeated + self.n_full <= 3

    def to_blk(self) -> list[list[int]]:
        """The structure as a MATLAB ``blk`` array (list of [r, c])."""
        return [b.to_blk() for b in self.blocks]

    def check_matrix_shape(self, shape: tuple[int, ...], name: str = "M") -> None:
        """Raise unless ``shape`` ends with (sum c, sum r)."""
        rows, cols = self.shape
        if tuple(shape[-2:]) != (rows, cols):
            raise ModelError(
                f"blocks {self.to_blk()} need '{name}' of size {rows}x{cols} (rows = sum of block columns c, "
                f"columns = sum of block rows r); got {shape[-2]}x{shape[-1]}"
            )


def block_structure(blk) -> BlockStructure:
    """Validate a ``blk`` array (or pass a :class:`BlockStructure` through).

    Raises
    ------
    ModelError
        If ``blk`` is not an m x 2 array of integers, has a real (negative) or empty block.
    """
    if isinstance(blk, BlockStructure):
        return blk
    try:
        array = np.asarray(blk, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"'blocks': expected an m x 2 array of integers [r, c], got {blk!r}") from None
    if array.ndim == 1 and array.size == 2:
        array = array[None]
    if array.ndim != 2 or array.shape[1] != 2 or array.shape[0] == 0:
        raise ModelError(f"'blocks': expected an m x 2 array of integers [r, c], got shape {array.shape}")
    if not np.all(np.isfinite(array)) or np.any(array != np.round(array)):
        raise ModelError(f"'blocks': entries must be integers, got {array.tolist()}")
    return BlockStructure(tuple(_block(int(r), int(c), i) for i, (r, c) in enumerate(array)))


def _block(r: int, c: int, index: int) -> Block:
    if r < 0:
        raise ModelError(f"'blocks' row {index}: [{r}, {c}] is a real block; only complex blocks are supported")
    if r == 0 or c < 0:
        raise ModelError(f"'blocks' row {index}: [{r}, {c}] is not a block; expected [r, 0] or [r, c] with r, c >= 1")
    if c == 0:
        return Block(r, r, repeated=r > 1)
    return Block(r, c, repeated=False)


def _slices(sizes: list[int]) -> list[slice]:
    edges = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
    return [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]
