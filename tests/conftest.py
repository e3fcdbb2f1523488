import os
from pathlib import Path

import pytest

DATA = Path(os.environ.get("CLUMPCORE_DATA", Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "grains"))


@pytest.fixture(scope="session")
def grains_dir():
    if not DATA.is_dir():
        pytest.skip(f"real grain data not present at {DATA}")
    return DATA


def write_grain_image(path, shapes, gap: int = 10) -> None:
    """One binary image (0/255) holding every (AnalyticShape, diameter_px) side by side, ``gap``
    pixels apart and from the edges."""
    import cv2
    import numpy as np

    from clumpcore import synthetic

    tiles = [synthetic.rasterize(s, d, margin=6) for s, d in shapes]
    h = max(t.shape[0] for t in tiles)
    img = np.zeros((h + 2 * gap, sum(t.shape[1] + gap for t in tiles) + gap), np.uint8)
    x = gap
    for t in tiles:
        img[gap:gap + t.shape[0], x:x + t.shape[1]] = t
        x += t.shape[1] + gap
    cv2.imwrite(str(path), 255 * img)


def sigterm_when(when):
    """A context in which every DirectShear step chunk raises SIGTERM once ``when(test)`` holds
    for the test after it: the test stops at that chunk's end with a checkpoint."""
    import contextlib
    import signal

    from clumpcore.shear import DirectShear

    @contextlib.contextmanager
    def patched():
        orig = DirectShear._step

        def step(self, k):
            orig(self, k)
            if when(self):
                signal.raise_signal(signal.SIGTERM)

        DirectShear._step = step
        try:
            yield
        finally:
            DirectShear._step = orig

    return patched()


def half_sheared(test) -> bool:
    """Past half of its shear (for sigterm_when)."""
    return test.stage == "shearing" and \
        test.world.steps_done - test.info["shear_start_step"] >= 0.5 * test.info["shear_steps_total"]
