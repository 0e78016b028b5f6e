"""The scene reference in docs/ is the one the dataclasses generate: it cannot drift from the code."""
from pathlib import Path

from cosim.scene.reference import render


def test_committed_scene_reference_is_current():
    committed = (Path(__file__).resolve().parents[1] / "docs" / "scene_reference.md").read_text()
    assert committed == render(), "regenerate with: python -m cosim.scene.reference > docs/scene_reference.md"


def test_every_key_is_documented():
    for line in render().splitlines():
        if line.startswith("| `"):
            assert line.rstrip().rstrip("|").strip().split("|")[-1].strip(), f"undocumented: {line}"
