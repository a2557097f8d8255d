"""experiments.compact_figures: a large figure is rewritten small, a compact one is left alone."""

import numpy as np
from PIL import Image

from eval.common import MAX_FIGURE_SIDE
from experiments import compact_figures


def test_large_figures_are_compacted_and_compact_ones_left_as_they_are(tmp_path):
    rng = np.random.default_rng(0)
    Image.fromarray(rng.integers(0, 256, (300, 2 * MAX_FIGURE_SIDE, 3), dtype=np.uint8)).save(tmp_path / "big.png")
    Image.fromarray(np.zeros((10, 10, 3), dtype=np.uint8)).convert("P").save(tmp_path / "small.png")
    small = (tmp_path / "small.png").read_bytes()
    before, after = compact_figures.main([str(tmp_path)])
    assert after < before and (tmp_path / "small.png").read_bytes() == small
    with Image.open(tmp_path / "big.png") as image:
        assert image.size == (MAX_FIGURE_SIDE, 150) and image.mode == "P"
    assert compact_figures.main([str(tmp_path)])[0] == after  # a second pass changes nothing
