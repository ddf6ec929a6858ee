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


def test_scene_readme_examples_shade(tmp_path):
    """Every whole scene (a TOML block with its `format` line) of scenes/README.md shades (the example
    had defined one material for the spheres G-buffer's 24 ids)."""
    import re

    import numpy as np

    import phongcl
    from phongcl.scene import parse_scene, tomllib

    text = (ROOT / "scenes" / "README.md").read_text()
    blocks = [b for b in re.findall(r"```toml\n(.*?)```", text, re.S) if b.startswith('format = "phongcl/1"')]
    assert blocks
    for block in blocks:
        data = tomllib.loads(block)
        data["gbuffer"] = {**data["gbuffer"], "width": 32, "height": 18}
        for light in data.get("lights", []):
            if "ies" in light:
                light["ies"] = str(ROOT / "scenes" / light["ies"])
        image = phongcl.shade(parse_scene(data, ROOT / "scenes" / "example.toml"))
        assert image.shape == (18, 32, 4) and np.isfinite(image).all()
