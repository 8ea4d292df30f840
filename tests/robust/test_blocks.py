import pytest

from ilcbase.errors import ModelError
from robust.blocks import block_structure


def test_blk_convention_sizes_and_slices():
    s = block_structure([[2, 0], [1, 1], [1, 0], [2, 3]])
    assert [b.repeated for b in s.blocks] == [True, False, False, False]
    assert s.shape == (2 + 1 + 1 + 3, 2 + 1 + 1 + 2)  # M is (sum c) x (sum r)
    assert s.row_slices[3] == slice(4, 7) and s.col_slices[3] == slice(4, 6)
    assert s.to_blk() == [[2, 0], [1, 1], [1, 1], [2, 3]]
    assert (s.n_repeated, s.n_full) == (1, 3)


@pytest.mark.parametrize(
    "blk, exact",
    [([[1, 1], [1, 1], [2, 2]], True), ([[2, 0], [1, 1]], True), ([[3, 0]], True),
     ([[1, 1]] * 4, False), ([[2, 0], [2, 0]], False), ([[2, 0], [1, 1], [1, 1]], False)],
)
def test_exactness_is_2S_plus_F_at_most_3(blk, exact):
    assert block_structure(blk).exact is exact


@pytest.mark.parametrize(
    "blk, message",
    [
        ([[-2, 0]], r"row 0: \[-2, 0\] is a real block"),
        ([[1, 1], [0, 2]], r"row 1: \[0, 2\] is not a block"),
        ([[1.5, 1]], "must be integers"),
        ([[1, 1, 1]], "m x 2 array"),
        ([], "m x 2 array"),
        ("ab", "m x 2 array"),
    ],
)
def test_bad_structures(blk, message):
    with pytest.raises(ModelError, match=message):
        block_structure(blk)


def test_matrix_shape_check_names_the_expected_size():
    with pytest.raises(ModelError, match=r"need 'M' of size 4x4 .* got 3x4"):
        block_structure([[1, 1], [1, 1], [2, 2]]).check_matrix_shape((10, 3, 4))
