import os
from pathlib import Path

import pytest

DATA = Path(os.environ.get("CLUMPCORE_DATA", Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "grains"))


@pytest.fixture(scope="session")
def grains_dir():
    if not DATA.is_dir():
        pytest.skip(f"real grain data not present at {DATA}")
    return DATA
