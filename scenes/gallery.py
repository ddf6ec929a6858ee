"""Render the README pictures into docs/images/: `python scenes/gallery.py` (a few seconds on a CPU).

Each scene is one `phongcl shade` command (printed as it runs); phong_vs_blinn is rendered twice
and the two halves are put side by side (Phong left, Blinn right).
"""
import subprocess
import sys
from pathlib import Path

import numpy as np
import OpenImageIO as oiio

HERE = Path(__file__).resolve().parent
OUT = HERE.parent / "docs" / "images"
SHOTS = [
    ("blender_suzanne.toml", "blender_suzanne.png", ["--tonemap", "reinhard", "--exposure", "0.5"]),
    ("studio.toml", "studio.png", []),
    ("fog.toml", "fog.jpg", []),
]


def shade(scene: str, output: Path, extra: list[str]) -> None:
    cmd = [sys.executable, "-m", "phongcl.cli", "shade", str(HERE / scene), "-o", str(output), *extra]
    print(" ".join(["phongcl"] + cmd[3:]))
    subprocess.run(cmd, check=True)


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    for scene, name, extra in SHOTS:
        shade(scene, OUT / name, extra)
    halves = []
    for model in ("phong", "blinn"):
        path = OUT / f".{model}.png"
        shade("phong_vs_blinn.toml", path, ["--specular", model])
        halves.append(oiio.ImageBuf(str(path)).get_pixels(oiio.UINT8))
        path.unlink()
    gap = np.full((halves[0].shape[0], 6, halves[0].shape[2]), 255, np.uint8)
    both = np.concatenate([halves[0], gap, halves[1]], axis=1)
    out = oiio.ImageOutput.create(str(OUT / "phong_vs_blinn.png"))
    out.open(str(OUT / "phong_vs_blinn.png"), oiio.ImageSpec(both.shape[1], both.shape[0], both.shape[2], "uint8"))
    out.write_image(both)
    out.close()
    print(f"wrote {OUT / 'phong_vs_blinn.png'}")


if __name__ == "__main__":
    main()
