"""The documentation states what the code does."""
from pathlib import Path

from phongcl.scene import format_reference

ROOT = Path(__file__).resolve().parents[1]


def test_scene_readme_field_tables_match_the_model():
    text = (ROOT / "scenes" / "README.md").read_text()
    tables = text.split("<!-- fields:begin -->\n", 1)[1].split("<!-- fields:end -->", 1)[0]
    assert tables == format_reference(), "run: python -m phongcl.scene scenes/README.md"


def test_readme_has_the_two_setup_commands():
    text = (ROOT / "README.md").read_text()
    assert "pip install ." in text and "phongcl shade scenes/" in text
    assert "pip install '.[test]'" in text and "python -m pytest" in text
