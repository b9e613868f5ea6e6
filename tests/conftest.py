import glob
import os
import sys

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TESTS = os.path.dirname(os.path.abspath(__file__))
# the tests mirror the layers; a test module may use another layer's helpers (the oracle's states)
LAYERS = ("generator", "runtime", "oracle", "harness")
for _d in (TESTS,) + tuple(os.path.join(TESTS, layer) for layer in LAYERS):
    if _d not in sys.path:
        sys.path.insert(0, _d)


def example_robot(relpath: str) -> str:
    """Path of a URDF shipped by the example-robot-data wheel (public robots of other shapes)."""
    hits = glob.glob(os.path.join(sys.prefix, "lib", "python3*", "site-packages", "cmeel.prefix", "share",
                                  "example-robot-data", "robots", relpath))
    if not hits:
        pytest.fail(f"example-robot-data does not ship {relpath}: pip install example-robot-data")
    return hits[0]


@pytest.fixture
def write_urdf(tmp_path):
    def _write(text: str, name: str = "robot.urdf") -> str:
        path = tmp_path / name
        path.write_text(text)
        return str(path)
    return _write
